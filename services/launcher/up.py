"""``coexplore up``: run ``deploy/compose.yaml`` as local processes (ARCHITECTURE.md §1, §8).

Services start in dependency order, each once its dependencies are healthy (the compose
healthchecks, evaluated in-process: zenoh liveliness for the lockstep services, HTTP for
the VLM stub, a session for the router). Their output is prefixed with their name. The
run ends when the simulator publishes the episode summary; then every process is asked to
stop (SIGTERM), given a grace period, and killed if it has not. A service that dies
meanwhile is started again (``--restarts``, with back-off; ``services/launcher/supervise``):
it joins the running episode and resumes its state from ``--state-dir``. Ctrl-C and
SIGTERM stop everything at any time. Children die with the launcher even if it is
killed (PR_SET_PDEATHSIG).
The exit code is the mission outcome: 0 accepted, 1 violated / infeasible / timeout,
3 the run broke (a service failed, no summary), 130 interrupted.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import ctypes
import math
import os
import re
import secrets
import signal
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from common import codec, keys
from common.bus.base import Bus, BusError, Subscription
from common.bus.zenoh_bus import open_bus
from common.codec import DecodeError
from common.msgs import OUTCOME_EXIT_CODES, EpisodeSummary, Health
from common.settings import BusParams, Settings
from services.launcher.compose import ComposeError, ServiceSpec, load_compose
from services.launcher.healthcheck import check
from services.launcher.ports import check_port
from services.launcher.supervise import Restart, RestartPolicy

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_COMPOSE = REPO_ROOT / "deploy" / "compose.yaml"
DEFAULT_MISSION = "missions/find_fridge.yaml"
LOCKSTEP_SERVICES = ("sim_bridge", "mapping", "perception", "mission", "planner")
#: Stopped last, in this order, once the lockstep services are done.
INFRASTRUCTURE = ("vlm_stub", "router")
#: Compose profile of the live Foxglove view (``--foxglove``).
FOXGLOVE_PROFILE = "foxglove"
DEFAULT_FOXGLOVE_PORT = 8765
EXIT_CODES = OUTCOME_EXIT_CODES
GRACE_S = 10.0
#: A robot id is one key chunk: no separators or wildcards of zenoh key expressions.
ROBOT_ID = re.compile(r"[A-Za-z0-9_-]{1,64}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coexplore up",
        description=(
            "Bring up the coexplore services from deploy/compose.yaml as local processes, "
            "run one mission episode in a simulated house, print a summary. "
            "Exit code: 0 mission accomplished, 1 violated/infeasible/timeout, 3 the run "
            "broke, 130 interrupted."
        ),
    )
    parser.add_argument(
        "--mission",
        default=DEFAULT_MISSION,
        help=f"mission file (YAML, see missions/), default {DEFAULT_MISSION}",
    )
    parser.add_argument(
        "--placeholders",
        default="",
        help="values of a mission family's placeholders, e.g. a=fridge,b=bed",
    )
    parser.add_argument(
        "--house",
        default="two_room",
        help="two_room, generated (seeded by --seed) or a ProcTHOR house JSON",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the episode: house generation, sensor noise, VLM errors",
    )
    parser.add_argument(
        "--clock",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: deterministic, as fast as the slowest service "
        "(default); realtime: wall-clock time, as on a robot",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="real-time rate factor (--clock realtime), e.g. 2 = twice as fast",
    )
    parser.add_argument(
        "--max-sim-time",
        type=float,
        default=600.0,
        help="end the episode as a timeout after this many simulated seconds",
    )
    parser.add_argument(
        "--only",
        default="",
        help="comma-separated subset of services to run here (the others run "
        "elsewhere, reached through --connect)",
    )
    parser.add_argument(
        "--connect",
        default="",
        help="zenoh endpoint of a router elsewhere (with --only and no router)",
    )
    parser.add_argument(
        "--port", type=int, default=7447, help="port of the local zenoh router (default 7447)"
    )
    parser.add_argument(
        "--listen-all",
        action="store_true",
        help="the local router (and the --foxglove server) listen on every interface "
        "(0.0.0.0), so that services and Foxglove on other machines can connect; "
        "default: loopback only",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=DEFAULT_FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help="also run the viewer: a live Foxglove WebSocket server on PORT (default "
        f"{DEFAULT_FOXGLOVE_PORT}); open ws://127.0.0.1:PORT in Foxglove",
    )
    parser.add_argument(
        "--vlm-url",
        default="",
        help="OpenAI-compatible VLM server to use instead of the stub, e.g. http://gpu-box:8000/v1",
    )
    parser.add_argument("--vlm-port", type=int, default=8901, help="port of the VLM stub")
    parser.add_argument("--robot", default="robot1", help="robot id (key prefix)")
    parser.add_argument(
        "--episode",
        default="",
        help="episode id stamped on every message (default: a new random one when the "
        "simulator runs here; give the robot's to services joining with --connect)",
    )
    from services.planner.node import STRATEGIES

    parser.add_argument(
        "--strategy",
        choices=sorted(STRATEGIES),
        default="frontier_then_target",
        help="planner strategy: frontier_then_target (nearest frontier until a target is "
        "known, the default), coexplore (the paper's joint plan over exploration and mission "
        "waypoints, eqs. 5-10), or a baseline of the paper's Table I",
    )
    parser.add_argument(
        "--start",
        default="",
        metavar="X,Y,YAW",
        help="the robot's start pose [m, m, rad] instead of the house's (as benchmark episodes)",
    )
    parser.add_argument(
        "--house-seed",
        type=int,
        default=None,
        help="seed of a generated house when it differs from --seed",
    )
    parser.add_argument(
        "--compose",
        type=Path,
        default=DEFAULT_COMPOSE,
        help="compose file to run (default deploy/compose.yaml)",
    )
    parser.add_argument(
        "--state-dir",
        type=Path,
        default=None,
        help="where services persist state for restarts (default: a new temporary directory)",
    )
    parser.add_argument(
        "--restarts",
        type=int,
        default=3,
        help="times a service that dies is started again, with back-off (it joins the "
        "running episode and resumes its state); 0: a dying service ends the run (default 3)",
    )
    parser.add_argument("--quiet", action="store_true", help="do not echo service logs")
    return parser


@dataclass
class Child:
    spec: ServiceSpec
    process: asyncio.subprocess.Process
    reader: asyncio.Task[None]
    started_s: float = field(default_factory=time.monotonic)


def _die_with_parent() -> None:
    """In the child, before exec: get SIGTERM when the launcher dies (Linux)."""
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _resolve(path: str) -> Path:
    """A user's path, relative to where they are, else to the repository (``missions/``)."""
    p = Path(path).expanduser()
    if p.is_absolute():
        return p
    here = Path.cwd() / p
    return here.resolve() if here.exists() else REPO_ROOT / p


class Launcher:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.children: dict[str, Child] = {}
        self.summary: EpisodeSummary | None = None
        self.health: dict[str, Health] = {}
        self.interrupted = False
        self.failed: list[str] = []
        #: Set once the launcher itself stops the services: exits are then expected.
        self._stopping = False
        self._event = asyncio.Event()
        self._bus: Bus | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self.restarts = RestartPolicy(max_restarts=args.restarts)
        #: The services' environment (set once the inputs are checked; restarts reuse it).
        self._env: dict[str, str] = {}
        self._started_s = time.monotonic()

    # ------------------------------------------------------------ environment
    def environment(self, state_dir: Path) -> dict[str, str]:
        a = self.args
        router = a.connect or f"tcp/127.0.0.1:{a.port}"
        vlm_url = a.vlm_url or f"http://127.0.0.1:{a.vlm_port}/v1"
        env = dict(os.environ)
        env.update(
            {
                "COEXPLORE_ROBOT_ID": a.robot,
                "COEXPLORE_EPISODE_ID": a.episode,
                "COEXPLORE_PARENT_PID": str(os.getpid()),
                "COEXPLORE_SEED": str(a.seed),
                "COEXPLORE_CLOCK_MODE": a.clock,
                "COEXPLORE_REALTIME_RATE": str(a.rate),
                "COEXPLORE_MAX_SIM_TIME_S": str(a.max_sim_time),
                "COEXPLORE_ROUTER": router,
                "COEXPLORE_ROUTER_LISTEN": f"tcp/{'0.0.0.0' if a.listen_all else '127.0.0.1'}:"
                f"{a.port}",
                "COEXPLORE_VLM_URL": vlm_url,
                "COEXPLORE_VLM_HOST": "127.0.0.1",
                "COEXPLORE_VLM_PORT": str(a.vlm_port),
                "COEXPLORE_MISSION_FILE": str(a.mission),
                "COEXPLORE_PLACEHOLDERS": a.placeholders,
                "COEXPLORE_HOUSE": str(a.house),
                "COEXPLORE_STRATEGY": a.strategy,
                "COEXPLORE_STATE_DIR": str(state_dir),
                "COEXPLORE_FOXGLOVE_HOST": "0.0.0.0" if a.listen_all else "127.0.0.1",
                "COEXPLORE_FOXGLOVE_PORT": str(a.foxglove or DEFAULT_FOXGLOVE_PORT),
                "PYTHONUNBUFFERED": "1",
            }
        )
        if a.start:
            env["COEXPLORE_WORLD__START"] = "[" + a.start + "]"
        if a.house_seed is not None:
            env["COEXPLORE_WORLD__HOUSE_SEED"] = str(a.house_seed)
        return env

    def check_options(self) -> None:
        """Numeric ranges and names of the options (ValueError names the option)."""
        a = self.args

        def within(option: str, value: float, low: float, high: float, *, open_low: bool) -> None:
            ok = math.isfinite(value) and (value > low if open_low else value >= low)
            if not ok or value > high:
                bound = f"({low:g}" if open_low else f"[{low:g}"
                raise ValueError(f"{option} {value:g}: must lie in {bound}, {high:g}]")

        within("--rate", a.rate, 0.0, 100.0, open_low=True)
        within("--seed", a.seed, 0, 2**63 - 1, open_low=False)
        within("--max-sim-time", a.max_sim_time, 0.0, 1_000_000.0, open_low=True)
        within("--restarts", a.restarts, 0, 100, open_low=False)
        if a.house_seed is not None:
            within("--house-seed", a.house_seed, 0, 2**63 - 1, open_low=False)
        for option, port in (("--port", a.port), ("--vlm-port", a.vlm_port)) + (
            (("--foxglove", a.foxglove),) if a.foxglove is not None else ()
        ):
            within(option, port, 1, 65535, open_low=False)
        if not ROBOT_ID.fullmatch(a.robot):
            raise ValueError(f"--robot {a.robot!r}: 1-64 letters, digits, '_' or '-'")
        if a.episode and not ROBOT_ID.fullmatch(a.episode):
            raise ValueError(f"--episode {a.episode!r}: 1-64 letters, digits, '_' or '-'")
        if a.connect and not re.fullmatch(r"(tcp|tls|udp|quic)/[^\s]+:\d+", a.connect):
            raise ValueError(f"--connect {a.connect!r}: expected e.g. tcp/192.168.1.10:7447")

    def check_inputs(self) -> None:
        """Reject a bad option, mission or house before anything starts (ValueError says
        where, in one line)."""
        from common.ltlf.compiler import compile_ltlf
        from common.ltlf.mission_file import load_mission, mission_formula, parse_placeholders
        from common.world.load import check_house_file

        self.check_options()
        # The services run in the repository: hand them absolute paths.
        self.args.mission = str(_resolve(self.args.mission))
        if self.args.house not in ("two_room", "generated"):
            self.args.house = str(_resolve(self.args.house))
        spec = load_mission(self.args.mission, parse_placeholders(self.args.placeholders) or None)
        compile_ltlf(mission_formula(spec), tuple(spec.atoms))
        house = str(self.args.house)
        if house not in ("two_room", "generated"):
            if not Path(house).is_file():
                raise ValueError(f"--house {house}: not two_room, generated or a house JSON file")
            try:
                check_house_file(house)
            except ValueError as exc:
                raise ValueError(f"--house {house}: {exc}") from exc
        if self.args.start:
            try:
                values = [float(v) for v in self.args.start.split(",")]
            except ValueError:
                values = []
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise ValueError(f"--start {self.args.start}: expected X,Y,YAW (three numbers)")

    def check_environment(self, env: dict[str, str]) -> None:
        """The settings every service will read (COEXPLORE_* variables included), so that
        a bad override fails here, in one line, not in each service."""
        from pydantic import ValidationError

        names = {k: v for k, v in env.items() if k.startswith("COEXPLORE_")}
        try:
            with _environment(names):
                Settings()
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise ValueError(f"settings {where}: {first['msg']} (from COEXPLORE_*)") from None

    def check_ports(self, names: list[str]) -> None:
        """Ports this run listens on must be free: a taken router port would make the
        services join someone else's router."""
        a = self.args
        host = "0.0.0.0" if a.listen_all else "127.0.0.1"
        if "router" in names:
            check_port("the zenoh router", "--port", host, a.port)
        if "vlm_stub" in names:
            check_port("the VLM stub", "--vlm-port", "127.0.0.1", a.vlm_port)
        if "viewer" in names:
            check_port("the Foxglove view", "--foxglove", host, a.foxglove or DEFAULT_FOXGLOVE_PORT)

    def selected(self, specs: dict[str, ServiceSpec]) -> list[str]:
        """The services to run here: those of no profile or an active one (``--foxglove``
        activates the viewer's), restricted to ``--only``, which may also name an
        optional service directly (as ``docker compose up NAME`` may)."""
        names = list(specs)
        active = frozenset({FOXGLOVE_PROFILE} if self.args.foxglove is not None else ())
        wanted: list[str] = []
        if self.args.only:
            wanted = [n.strip() for n in self.args.only.split(",") if n.strip()]
            unknown = [n for n in wanted if n not in specs]
            if unknown:
                raise ComposeError(f"--only: unknown services {unknown}; known: {names}")
            names = [n for n in names if n in wanted]
        names = [n for n in names if specs[n].enabled(active) or n in wanted]
        if self.args.vlm_url:
            names = [n for n in names if n != "vlm_stub"]
        if "router" not in names and not self.args.connect and self.args.only:
            raise ComposeError("--only without the router needs --connect ENDPOINT")
        return names

    def settings_for_checks(self, env: dict[str, str]) -> Settings:
        return Settings(
            robot_id=self.args.robot,
            bus=BusParams(connect=(env["COEXPLORE_ROUTER"],), connect_timeout_s=15.0),
            vlm=Settings().vlm.model_copy(update={"url": env["COEXPLORE_VLM_URL"]}),
        )

    # --------------------------------------------------------------- processes
    async def start(self, spec: ServiceSpec, env: dict[str, str]) -> None:
        command = list(spec.command)
        if command and command[0] in ("python", "python3"):
            command[0] = sys.executable
        process = await asyncio.create_subprocess_exec(
            *command,
            cwd=REPO_ROOT,
            env={**env, **spec.environment},
            stdin=asyncio.subprocess.DEVNULL,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.STDOUT,
            start_new_session=True,  # Ctrl-C reaches the launcher only; it stops them in order
            preexec_fn=_die_with_parent,
        )
        if not self.args.quiet:
            print(
                f"{spec.name:<10} | started: {' '.join(spec.command)} (pid {process.pid})",
                flush=True,
            )
        reader = asyncio.create_task(self._echo(spec.name, process))
        self.children[spec.name] = Child(spec, process, reader)
        self._tasks.append(asyncio.create_task(self._watch_exit(spec.name, process)))

    async def _echo(self, name: str, process: asyncio.subprocess.Process) -> None:
        assert process.stdout is not None
        width = max(10, len(name))
        async for raw in process.stdout:
            if not self.args.quiet:
                line = raw.decode(errors="replace").rstrip()
                print(f"{name:<{width}} | {line}", flush=True)

    async def _watch_exit(self, name: str, process: asyncio.subprocess.Process) -> None:
        code = await process.wait()
        # sim_bridge exits with its episode's outcome (1: violated, infeasible, timeout).
        outcome = name == "sim_bridge" and code == 1
        over = self.summary is not None or self.interrupted
        if code != 0 and not outcome and not self._stopping and not over:
            decision = self.restarts.decide(
                name,
                code,
                time.monotonic() - self._started_s,
                restartable=self.children[name].spec.restartable,
            )
            if isinstance(decision, Restart):
                self._tasks.append(asyncio.create_task(self._restart(decision)))
            else:
                self.failed.append(decision)
        self._event.set()

    async def _restart(self, restart: Restart) -> None:
        """Start a service that died again after its back-off (supervise.RestartPolicy)."""
        name = restart.service
        if not self.args.quiet:
            print(
                f"{name:<10} | {restart.cause}: starting it again in {restart.delay_s:.1f} s",
                flush=True,
            )
        # The back-off itself: a crash loop must not spin (not a wait for an event).
        await asyncio.sleep(restart.delay_s)
        if self._stopping or self._done():
            return
        try:
            await self.start(self.children[name].spec, self._env)
        except OSError as exc:
            self.failed.append(f"{name} could not be started again: {exc}")
            self._event.set()

    async def wait_healthy(self, name: str, settings: Settings) -> None:
        spec = self.children[name].spec if name in self.children else None
        hc = spec.healthcheck if spec else None
        interval = min(hc.interval_s, 0.5) if hc else 0.5
        deadline = time.monotonic() + (hc.interval_s * hc.retries if hc else 60.0)
        while time.monotonic() < deadline:
            child = self.children.get(name)
            if child is not None and child.process.returncode is not None:
                raise RuntimeError(f"{name} exited with code {child.process.returncode}")
            if await check(name, settings, None if name in ("router", "vlm_stub") else self._bus):
                return
            await asyncio.sleep(interval)  # the polling interval of a compose healthcheck
        raise RuntimeError(f"{name} did not become healthy")

    async def stop_all(self) -> None:
        self._stopping = True
        observers = [n for n, c in self.children.items() if c.spec.profiles]
        lockstep = [n for n in self.children if n not in INFRASTRUCTURE and n not in observers]
        infra = [n for n in INFRASTRUCTURE if n in self.children]
        # Lockstep services end by themselves after the final tick; give them a moment.
        await self._terminate(lockstep, wait_first_s=GRACE_S if self.summary else 0.0)
        # Observers (the viewer) never end by themselves: they watch until the end.
        await self._terminate(observers, wait_first_s=0.0)
        await self._close_bus()
        for name in infra:
            await self._terminate([name], wait_first_s=0.0)
        for child in self.children.values():
            with contextlib.suppress(asyncio.CancelledError):
                await child.reader

    async def _terminate(self, names: list[str], wait_first_s: float) -> None:
        procs = [self.children[n].process for n in names]
        if wait_first_s > 0:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(asyncio.gather(*(p.wait() for p in procs)), wait_first_s)
        for proc in procs:
            if proc.returncode is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGTERM)
        try:
            await asyncio.wait_for(asyncio.gather(*(p.wait() for p in procs)), GRACE_S)
        except TimeoutError:
            for proc in procs:
                if proc.returncode is None:
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(proc.pid, signal.SIGKILL)
            await asyncio.gather(*(p.wait() for p in procs))

    # --------------------------------------------------------------------- bus
    async def _open_bus(self, settings: Settings) -> None:
        # The router answered its healthcheck; a loaded machine may still refuse the
        # first session: retry within the connect timeout rather than fail the run.
        deadline = time.monotonic() + settings.bus.connect_timeout_s
        while True:
            try:
                bus = await open_bus(settings.bus)
                break
            except BusError:
                if time.monotonic() > deadline:
                    raise RuntimeError(
                        f"cannot open a session with the router {settings.bus.connect[0]}"
                    ) from None
                await asyncio.sleep(0.5)
        self._bus = bus
        episode = bus.subscribe(keys.episode(self.args.robot))
        health = bus.subscribe(keys.health(self.args.robot, "*"))
        self._tasks.append(asyncio.create_task(self._on_episode(episode)))
        self._tasks.append(asyncio.create_task(self._on_health(health)))

    def _ours(self, episode: str) -> bool:
        return not self.args.episode or not episode or episode == self.args.episode

    async def _on_episode(self, sub: Subscription) -> None:
        async for sample in sub:
            try:
                summary = codec.decode(sample.payload, EpisodeSummary)
            except DecodeError:
                continue
            if not self._ours(summary.header.episode):
                continue
            self.summary = summary
            self._event.set()

    async def _on_health(self, sub: Subscription) -> None:
        async for sample in sub:
            with contextlib.suppress(DecodeError):
                msg = codec.decode(sample.payload, Health)
                if not self._ours(msg.header.episode):
                    continue
                previous = self.health.get(msg.service)
                if msg.status == "stopped" and previous is not None:
                    # Keep how it was doing while it ran, with its final counters.
                    msg = msg.model_copy(update={"status": previous.status})
                self.health[msg.service] = msg

    async def _close_bus(self) -> None:
        for task in self._tasks:
            task.cancel()
        if self._bus is not None:
            await self._bus.close()
            self._bus = None

    # -------------------------------------------------------------------- run
    def _done(self) -> bool:
        if self.interrupted or self.failed:
            return True
        sim = self.children.get("sim_bridge")
        if sim is not None:
            return self.summary is not None or sim.process.returncode is not None
        if self.summary is not None:
            return True
        return all(c.process.returncode is not None for c in self.children.values())

    async def run(self) -> int:
        loop = asyncio.get_running_loop()

        def interrupt() -> None:
            self.interrupted = True
            self._event.set()

        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, interrupt)
        wall_start = time.monotonic()
        with tempfile.TemporaryDirectory(prefix="coexplore-") as tmp:
            state_dir = self.args.state_dir or Path(tmp)
            try:
                self.check_inputs()
                if not self.args.episode and not self.args.connect:
                    # One id per run: an orphan of an earlier run cannot feed this one.
                    self.args.episode = secrets.token_hex(6)
                env = self._env = self.environment(state_dir)
                self.check_environment(env)
                specs = load_compose(self.args.compose, env)
                names = self.selected(specs)
                self.check_ports(names)
            except (ComposeError, ValueError) as exc:
                print(f"coexplore up: {exc}", file=sys.stderr)
                return 2
            settings = self.settings_for_checks(env)
            try:
                await self._bring_up(specs, names, env, settings)
                while not self._done():
                    self._event.clear()
                    if self._done():
                        break
                    await self._event.wait()
            except RuntimeError as exc:
                self.failed.append(str(exc))
            finally:
                await self.stop_all()
        self._print_summary(time.monotonic() - wall_start)
        if self.interrupted:
            return 130
        if self.summary is None or (self.failed and self.summary.outcome == "accepted"):
            return 3
        return EXIT_CODES.get(self.summary.outcome, 3)

    async def _bring_up(
        self,
        specs: dict[str, ServiceSpec],
        names: list[str],
        env: dict[str, str],
        settings: Settings,
    ) -> None:
        healthy: set[str] = set()
        for name in names:
            if self.interrupted or self.failed:
                return
            spec = specs[name]
            for dep, condition in spec.depends_on.items():
                if dep not in names or dep in healthy:
                    continue
                if condition == "service_healthy":
                    await self.wait_healthy(dep, settings)
                    healthy.add(dep)
                if dep == "router" and self._bus is None:
                    await self._open_bus(settings)
            if name != "router" and self._bus is None:
                if "router" not in healthy:
                    # A router that is still starting (here, or on the machine --connect
                    # names) refuses sessions: wait for it as its healthcheck would.
                    await self.wait_healthy("router", settings)
                    healthy.add("router")
                await self._open_bus(settings)
            await self.start(spec, env)
            if spec.profiles and spec.healthcheck is not None:
                # An optional observer (the viewer) is up before the episode starts, so
                # that it sees the episode from its first tick.
                await self.wait_healthy(name, settings)
                healthy.add(name)
                if name == "viewer" and not self.args.quiet:
                    port = env["COEXPLORE_FOXGLOVE_PORT"]
                    print(f"{name:<10} | Foxglove: open ws://127.0.0.1:{port}", flush=True)

    def _print_summary(self, wall_s: float) -> None:
        a = self.args
        lines = [
            "",
            "=" * 64,
            f"coexplore up  mission {a.mission}  house {a.house}  seed {a.seed}  clock {a.clock}",
        ]
        if a.episode:
            lines.append(f"  episode     {a.episode}")
        s = self.summary
        if s is not None and s.mission_name:
            # The mission that ran to the end: after `coexplore mission set`, not the file's.
            lines.append(f"  mission     {s.mission_name}   {s.formula}".rstrip())
        if s is not None:
            speed = s.sim_time_s / s.wall_time_s if s.wall_time_s > 0 else float("nan")
            if s.gt_satisfied is None:
                truth = "no ground truth (not simulated)"
            else:
                truth = "SATISFIED" if s.gt_satisfied else "NOT SATISFIED"
                if s.causes:
                    truth += "   causes: " + ", ".join(s.causes)
            lines += [
                f"  outcome     {s.outcome.upper()}   (the robot's own verdict)",
                f"  truth       {truth}",
                f"  why         {s.end_reason or '-'}",
                f"  sim time    {s.sim_time_s:.1f} s   (episode wall {s.wall_time_s:.1f} s, "
                f"{speed:.1f}x real time; total wall {wall_s:.1f} s)",
                f"  distance    {s.distance_m:.2f} m",
                f"  coverage    {100 * s.coverage:.1f} % of the free space",
                f"  collisions  {s.collisions}",
                f"  trajectory  {s.trajectory_sha256}",
            ]
        else:
            lines.append("  outcome     no episode summary (the run did not finish)")
        if self.interrupted:
            lines.append("  interrupted: every service was stopped")
        lines += self.restarts.summary_lines()
        for reason in self.failed:
            lines.append(f"  failure     {reason}")
        vlm = self._vlm_line()
        if vlm:
            lines.append(vlm)
        for name in LOCKSTEP_SERVICES:
            h = self.health.get(name)
            if h is not None:
                counters = ", ".join(f"{k} {v}" for k, v in sorted(h.counters.items()) if v)
                lines.append(f"  {name:<11} {h.status:<9} {counters or '-'}")
        lines.append("=" * 64)
        print("\n".join(lines), flush=True)

    def _vlm_line(self) -> str:
        """What went wrong with the VLM, from perception's health ("" when nothing did):
        UNREACHABLE or FAILING while an outage is still going on at the end, RECOVERED
        when every outage ended; the outages' number and length [s of the breaker's clock:
        simulation time in lockstep, wall time in real time]."""
        h = self.health.get("perception")
        if h is None:
            return ""
        c = h.counters
        failed, refused = c.get("vlm_errors", 0), c.get("breaker_rejected", 0)
        outages = c.get("vlm_outages", 0)
        if not failed and not refused and not outages:
            return ""
        unreachable = c.get("connection_errors", 0) or "connection error" in h.detail
        if outages and not c.get("vlm_down", 0):
            kind = "RECOVERED"
        else:
            kind = "UNREACHABLE" if unreachable else "FAILING"
        url = self.args.vlm_url or "the VLM stub"
        line = f"  vlm         {kind} ({url}): "
        if outages:
            # the breaker's clock: simulation time in lockstep, wall time in real time
            unit = "sim time" if self.args.clock == "lockstep" else "wall"
            total_s = c.get("vlm_outage_ms", 0) / 1000
            longest_s = c.get("vlm_outage_longest_ms", 0) / 1000
            if outages == 1:
                line += f"1 outage, {total_s:.1f} s {unit}; "
            else:
                line += f"{outages} outages, {total_s:.1f} s {unit} in all "
                line += f"(longest {longest_s:.1f} s); "
        line += f"{failed} questions failed, {refused} not asked"
        return line + (f"; {h.detail}" if h.detail else "")


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """``os.environ`` holding exactly ``values`` among COEXPLORE_* names, meanwhile."""
    saved = {k: v for k, v in os.environ.items() if k.startswith("COEXPLORE_")}
    for k in saved:
        del os.environ[k]
    os.environ.update(values)
    try:
        yield
    finally:
        for k in values:
            os.environ.pop(k, None)
        os.environ.update(saved)


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    try:
        return asyncio.run(Launcher(args).run())
    except KeyboardInterrupt:
        return 130
