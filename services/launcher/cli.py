"""The ``coexplore`` command (ARCHITECTURE.md §8).

Each sub-command lives in its own module exposing ``main(argv: list[str]) -> int``; the
module is imported only when its command runs, so ``coexplore --help`` stays fast.
"""

from __future__ import annotations

import importlib
import sys

#: command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "up": ("services.launcher.up", "bring up the services and run a mission"),
    "mission": ("services.mission.cli", "check or draw a mission file"),
    "house": ("services.sim_bridge.house_cli", "draw a house (ProcTHOR JSON or generated)"),
    "vlm": ("services.perception.cli", "probe an OpenAI-compatible VLM server"),
    "record": ("services.viewer.recorder", "record the bus to an MCAP file that Foxglove opens"),
    "render": ("services.viewer.render", "draw a recording's Foxglove view to a PNG"),
    "bench": ("bench.cli", "benchmarks: ltlf, geometry, ..."),
    "service": ("services.launcher.service", "run one service in this process"),
}


def _usage() -> str:
    lines = ["usage: coexplore COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "`coexplore COMMAND --help` describes a command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        print(_usage())
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"coexplore: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    try:
        code: int = module.main(rest)
    except BrokenPipeError:
        # The reader went away (`coexplore mission check F | head`): not an error.
        sys.stderr.close()
        return 0
    return code


if __name__ == "__main__":
    sys.exit(main())
