"""``coexplore bench ltlf [--quick] [--json FILE]``: our LTLf -> DFA compiler beside
LTLf2DFA (Python + MONA) and MONA alone, measured in the same run.

- Families: the five mission families of paper Table III; per tool the median time per
  formula and the ratio to ours, with the state counts of the three minimal DFAs
  (MONA's pre-initial state not counted; every count includes the rejecting sink).
- Growth: conjunctions of k two-step chains ``F(a1 & F b1) & ... `` (3^k states) and
  nested sequences ``F(a1 & F(a2 & ...))`` of n atoms (n + 1 states); each tool runs
  until it exceeds its time budget, and the table says where it stopped.

LTLf2DFA runs in a separate worker process (it writes a shared file inside its package,
and a formula that takes too long is stopped by killing the worker and its MONA child).
MONA alone compiles LTLf2DFA's MONA program for the formula, under a memory limit.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import select
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common.ltlf.compiler import compile_ltlf
from common.ltlf.parser import parse
from common.ltlf.syntax import to_text

FAMILIES: dict[str, str] = {
    "search": "F a",
    "sequential": "F(a & F(b & F c))",
    "avoidance": "F(a & F b) & G !c",
    "conjunctive": "F(a & F b) & F(c & F d)",
    "disjunctive": "(F(a & F b) & G !c) | (F(c & F d) & G !a)",
}
MONA_MEMORY_BYTES = 4 * 1024**3


def chains(k: int) -> str:
    return " & ".join(f"F(a{i} & F b{i})" for i in range(1, k + 1))


def nested(n: int) -> str:
    text = f"a{n}"
    for i in range(n - 1, 0, -1):
        text = f"a{i} & F({text})"
    return f"F({text})"


def oracle_text(formula: str) -> str:
    """The formula fully parenthesised, in the syntax LTLf2DFA reads."""
    return to_text(parse(formula), full_parens=True)


# -- ours ------------------------------------------------------------------------------


def time_ours(formula: str, budget_s: float, max_repeat: int) -> tuple[list[float], int]:
    """Per-compile times [s] (at least one run; more while within the budget)."""
    times: list[float] = []
    n_states = 0
    start = time.perf_counter()
    while len(times) < max_repeat:
        t0 = time.perf_counter()
        n_states = compile_ltlf(formula).n_states
        times.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget_s:
            break
    return times, n_states


# -- MONA alone ------------------------------------------------------------------------


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MONA_MEMORY_BYTES, MONA_MEMORY_BYTES))


def mona_program(formula: str) -> str:
    from ltlf2dfa.base import MonaProgram
    from ltlf2dfa.parser.ltlf import LTLfParser

    program: str = MonaProgram(LTLfParser()(oracle_text(formula))).mona_program()
    return program


def time_mona(formula: str, timeout_s: float, repeat: int) -> tuple[list[float], int | None, str]:
    """MONA's wall time per compile [s], its state count, and "" or why it stopped."""
    mona = shutil.which("mona")
    if mona is None:
        return [], None, "not installed"
    program = mona_program(formula)
    times: list[float] = []
    n_states: int | None = None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.mona"
        path.write_text(program, encoding="utf-8")
        for _ in range(repeat):
            t0 = time.perf_counter()
            try:
                done = subprocess.run(
                    [mona, "-q", "-u", "-w", str(path)],
                    capture_output=True,
                    text=True,
                    timeout=timeout_s,
                    preexec_fn=_limit_memory,
                    check=False,
                )
            except subprocess.TimeoutExpired:
                return times, n_states, f"timeout > {timeout_s:g} s"
            elapsed = time.perf_counter() - t0
            if done.returncode != 0 or "Automaton has" not in done.stdout:
                return times, n_states, f"failed (exit {done.returncode}, memory limit 4 GB?)"
            times.append(elapsed)
            n_states = _mona_states(done.stdout)
            if elapsed > timeout_s / 4:
                break
    return times, n_states, ""


def _mona_states(output: str) -> int:
    count = int(output.split("Automaton has", 1)[1].split()[0])
    unsat = "Formula is unsatisfiable" in output and count == 1
    return 1 if unsat else count - 1


# -- LTLf2DFA --------------------------------------------------------------------------

_WORKER = r"""
import json, sys, time
from ltlf2dfa.parser.ltlf import LTLfParser
parser = LTLfParser()
print(json.dumps({"ready": True}), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    times, dot = [], ""
    for _ in range(req["repeat"]):
        t0 = time.perf_counter()
        dot = parser(req["formula"]).to_dfa()
        times.append(time.perf_counter() - t0)
        if times[-1] > req["budget_s"]:
            break
    states = set()
    for row in dot.splitlines():
        row = row.strip()
        if "->" in row and not row.startswith("init"):
            a, b = row.split("[")[0].split("->")
            states.update((a.strip(), b.strip()))
    print(json.dumps({"times": times, "states": len(states) or 1}), flush=True)
"""


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="utf-8") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out: list[int] = []
    stack = [pid]
    while stack:
        for c in children.get(stack.pop(), []):
            out.append(c)
            stack.append(c)
    return out


@dataclass
class Ltlf2DfaWorker:
    """A Python process running LTLf2DFA's ``to_dfa``, restarted after a timeout."""

    proc: subprocess.Popen[str] | None = None
    available: bool = True
    startup_s: float = 0.0
    _log: list[str] = field(default_factory=list)

    def _start(self) -> None:
        t0 = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            preexec_fn=_limit_memory,  # inherited by its MONA child
        )
        ready = self._read(60.0)
        if ready is None:
            self.available = False
            self.close()
        self.startup_s = time.perf_counter() - t0

    def _read(self, timeout_s: float) -> dict[str, Any] | None:
        assert self.proc is not None and self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        if not ready:
            return None
        line = self.proc.stdout.readline()
        if not line:
            return None
        data: dict[str, Any] = json.loads(line)
        return data

    def run(
        self, formula: str, timeout_s: float, repeat: int
    ) -> tuple[list[float], int | None, str]:
        if not self.available:
            return [], None, "not installed"
        if self.proc is None:
            self._start()
            if not self.available:
                return [], None, "not installed"
        assert self.proc is not None and self.proc.stdin is not None
        request = {"formula": oracle_text(formula), "repeat": repeat, "budget_s": timeout_s / 4}
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        reply = self._read(timeout_s * max(1, repeat))
        if reply is None:
            self.close()
            return [], None, f"timeout > {timeout_s:g} s"
        return list(reply["times"]), int(reply["states"]), ""

    def close(self) -> None:
        if self.proc is None:
            return
        for pid in _descendants(self.proc.pid):  # MONA runs in its own session
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.proc.kill()
        self.proc.wait()
        self.proc = None


# -- the run ---------------------------------------------------------------------------


def _median_ms(times: list[float]) -> float | None:
    return statistics.median(times) * 1e3 if times else None


def _fmt_ms(x: float | None, note: str = "") -> str:
    if x is None:
        if note.startswith("timeout"):
            return note.replace("timeout ", "")
        if note.startswith("skipped"):
            return "(stopped)"
        if note.startswith("not attempted"):
            return "(not run)"
        return note or "-"
    return f"{x:.3f}" if x < 1 else f"{x:.1f}" if x < 1000 else f"{x / 1e3:.1f} s"


def _ratio(other: float | None, ours: float | None) -> str:
    if other is None or not ours:
        return "-"
    return f"{other / ours:.0f}x" if other / ours >= 10 else f"{other / ours:.1f}x"


def measure(
    formula: str,
    worker: Ltlf2DfaWorker,
    budgets: dict[str, float],
    repeats: dict[str, int],
    skip: set[str],
) -> dict[str, Any]:
    row: dict[str, Any] = {"formula": formula}
    times, n = time_ours(formula, budgets["ours"], repeats["ours"])
    row["ours"] = {"ms": _median_ms(times), "states": n, "runs": len(times)}
    runners: dict[str, Callable[[], tuple[list[float], int | None, str]]] = {
        "ltlf2dfa": lambda: worker.run(formula, budgets["ltlf2dfa"], repeats["ltlf2dfa"]),
        "mona": lambda: time_mona(formula, budgets["mona"], repeats["mona"]),
    }
    for tool, runner in runners.items():
        if tool in skip:
            row[tool] = {"ms": None, "states": None, "stopped": "skipped after a timeout"}
            continue
        t, states, stopped = runner()
        row[tool] = {"ms": _median_ms(t), "states": states, "runs": len(t), "stopped": stopped}
        if stopped:
            skip.add(tool)
    return row


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="coexplore bench ltlf", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--quick", action="store_true", help="smaller series, short budgets (< 1 min)"
    )
    parser.add_argument("--json", type=Path, help="write the figures as JSON")
    parser.add_argument(
        "--datasets",
        type=Path,
        metavar="DIR",
        help="instead: every *.ltlf / *.mona formula file under DIR, ours against MONA "
        "(see bench/ltlf_datasets.py)",
    )
    parser.add_argument(
        "--syntax",
        choices=("auto", "lydia", "ltlf2dfa", "ours"),
        default="auto",
        help="dialect of the dataset files (auto: .ltlf lydia, .mona LTLf2DFA)",
    )
    parser.add_argument("--timeout", type=float, default=30.0, help="CPU seconds per formula")
    parser.add_argument("--memory-gb", type=float, default=4.0, help="memory per formula")
    parser.add_argument("--progress", action="store_true", help="one line per formula")
    parser.add_argument(
        "--every", type=int, default=1, help="only every N-th file of the datasets (name order)"
    )
    args = parser.parse_args(argv)
    quick = bool(args.quick)
    if args.datasets is not None:
        return _datasets(args)

    budgets = {"ours": 0.5, "ltlf2dfa": 5.0 if quick else 60.0, "mona": 5.0 if quick else 60.0}
    fam_repeats = {"ours": 200, "ltlf2dfa": 3 if quick else 7, "mona": 5 if quick else 11}
    growth_repeats = {"ours": 20, "ltlf2dfa": 1 if quick else 3, "mona": 3}
    k_max = 6 if quick else 7
    n_series = [2, 4, 8, 12, 16, 24, 32] if quick else [2, 4, 8, 12, 16, 20, 24, 32]

    worker = Ltlf2DfaWorker()
    t_start = time.perf_counter()
    result: dict[str, Any] = {"quick": quick, "budgets_s": budgets}
    try:
        families = {}
        for name, formula in FAMILIES.items():
            families[name] = measure(formula, worker, budgets, fam_repeats, set())
        result["families"] = families
        result["ltlf2dfa_worker_startup_s"] = worker.startup_s

        growth: dict[str, list[dict[str, Any]]] = {"chains": [], "nested": []}
        skip: set[str] = set()
        for k in range(1, k_max + 1):
            row = measure(chains(k), worker, budgets, growth_repeats, skip)
            row["k"] = k
            growth["chains"].append(row)
        skip = set()
        for n in n_series:
            # MONA (alone or inside LTLf2DFA) runs out of memory at n=20 (24 GB measured).
            big = {"mona", "ltlf2dfa"} if n >= 20 else set()
            skip_now = skip | big
            row = measure(nested(n), worker, budgets, growth_repeats, skip_now)
            skip |= skip_now - big
            if big:
                for tool in big:
                    row[tool]["stopped"] = "not attempted (MONA > 24 GB at n=20)"
            row["n"] = n
            growth["nested"].append(row)
        result["growth"] = growth
    finally:
        worker.close()
    result["wall_s"] = time.perf_counter() - t_start

    print(render(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


def _datasets(args: argparse.Namespace) -> int:
    from bench import ltlf_datasets

    if not args.datasets.is_dir():
        print(f"coexplore bench ltlf: --datasets {args.datasets}: not a directory")
        return 2
    # --quick: every fourth file, 5 s per formula.
    timeout_s = min(args.timeout, 5.0) if args.quick else args.timeout
    families: dict[str, Any] = {}
    for name, formula in FAMILIES.items():
        times, n = time_ours(formula, 0.5, 200)
        mona_t, _mona_n, _ = time_mona(formula, 5.0, 5)
        families[name] = {"ours_ms": _median_ms(times), "states": n, "mona_ms": _median_ms(mona_t)}
    result = ltlf_datasets.run(
        args.datasets,
        args.syntax,
        timeout_s,
        args.memory_gb,
        4 if args.quick else args.every,
        args.progress,
    )
    result["mission_families"] = families
    print(ltlf_datasets.render(result["summaries"], timeout_s))
    print("\nmission families (ours: median of repeated compiles; MONA: wall time)")
    for name, fam in families.items():
        print(
            f"  {name:<12} ours {_fmt_ms(fam['ours_ms'])} ms  MONA {_fmt_ms(fam['mona_ms'])} ms"
            f"  ({fam['states']} states)"
        )
    print(f"wall time {result['wall_s']:.0f} s")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


def render(result: dict[str, Any]) -> str:
    lines = [
        "LTLf -> minimal DFA, median per formula in ms (ratio = tool / ours)",
        "",
        f"{'family':<12} {'ours':>8} {'LTLf2DFA':>10} {'ratio':>7} {'MONA':>8} {'ratio':>7}"
        f"  states ours/LTLf2DFA/MONA",
    ]
    for name, row in result["families"].items():
        o, lt, mo = row["ours"], row["ltlf2dfa"], row["mona"]
        lines.append(
            f"{name:<12} {_fmt_ms(o['ms']):>8} {_fmt_ms(lt['ms'], lt['stopped']):>10} "
            f"{_ratio(lt['ms'], o['ms']):>7} {_fmt_ms(mo['ms'], mo['stopped']):>8} "
            f"{_ratio(mo['ms'], o['ms']):>7}  {o['states']}/{lt['states']}/{mo['states']}"
        )
    for series, var in (("chains", "k"), ("nested", "n")):
        title = (
            "conjunction of k two-step chains F(a1 & F b1) & ... (3^k states)"
            if series == "chains"
            else "nested sequence F(a1 & F(a2 & ... F an)) (n + 1 states)"
        )
        lines += ["", title, f"{var:>3} {'states':>7} {'ours':>9} {'LTLf2DFA':>12} {'MONA':>12}"]
        for row in result["growth"][series]:
            o, lt, mo = row["ours"], row["ltlf2dfa"], row["mona"]
            lines.append(
                f"{row[var]:>3} {o['states']:>7} {_fmt_ms(o['ms']):>9} "
                f"{_fmt_ms(lt['ms'], lt.get('stopped', '')):>12} "
                f"{_fmt_ms(mo['ms'], mo.get('stopped', '')):>12}"
            )
    lines += [
        "",
        f"LTLf2DFA worker start-up (not counted): {result['ltlf2dfa_worker_startup_s']:.1f} s",
    ]
    lines.append(f"wall time {result['wall_s']:.1f} s")
    return "\n".join(lines)
