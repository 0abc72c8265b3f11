"""The bring-up end to end: the real processes over zenoh on loopback complete the default
mission; the same seed gives the same trajectory twice and the same trajectory as the
in-process run; Ctrl-C leaves no process and no zenoh shared-memory file behind."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.episode import run_in_process

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.e2e, pytest.mark.zenoh, pytest.mark.slow]


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def coexplore_up(*extra: str, timeout_s: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "services.launcher.cli",
            "up",
            "--port",
            str(free_port()),
            "--vlm-port",
            str(free_port()),
            *extra,
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def start_up(
    *extra: str,
    port: int | None = None,
    vlm_port: int | None = None,
    netns: str | None = None,
) -> subprocess.Popen[str]:
    """`coexplore up` in the background (in network namespace ``netns`` if given),
    output (stdout and stderr) on a pipe."""
    return subprocess.Popen(
        [
            *(["ip", "netns", "exec", netns] if netns else []),
            sys.executable,
            "-m",
            "services.launcher.cli",
            "up",
            "--port",
            str(port or free_port()),
            "--vlm-port",
            str(vlm_port or free_port()),
            *extra,
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def wait_for_planner(proc: subprocess.Popen[str]) -> None:
    """Read the output until the planner (the last service) has started."""
    assert proc.stdout is not None
    deadline = time.monotonic() + 120
    for line in proc.stdout:
        if line.startswith("planner"):
            return
        assert time.monotonic() < deadline, "services never came up"
    raise AssertionError("coexplore up ended before the planner started")


def digest(output: str) -> str:
    match = re.search(r"trajectory\s+([0-9a-f]{64})", output)
    assert match, output[-3000:]
    return match.group(1)


def shm_files() -> set[str]:
    shm = Path("/dev/shm")
    return {p.name for p in shm.glob("*.zenoh")} if shm.exists() else set()


@pytest.fixture(scope="module")
def first_run() -> subprocess.CompletedProcess[str]:
    return coexplore_up("--seed", "3")


def test_default_mission_is_accomplished_by_separate_processes(
    first_run: subprocess.CompletedProcess[str],
) -> None:
    assert first_run.returncode == 0, first_run.stdout[-4000:] + first_run.stderr[-2000:]
    assert "outcome     ACCEPTED" in first_run.stdout
    for name in ("sim_bridge", "mapping", "perception", "mission", "planner", "router"):
        assert re.search(rf"^{name}\s+\|", first_run.stdout, re.M), f"no log line of {name}"


def test_same_seed_same_trajectory_and_equal_to_in_process(
    first_run: subprocess.CompletedProcess[str],
) -> None:
    second = coexplore_up("--seed", "3")
    assert second.returncode == 0, second.stdout[-3000:]
    assert digest(second.stdout) == digest(first_run.stdout)
    in_process = run_in_process(seed=3)
    assert in_process.summary is not None and in_process.summary.outcome == "accepted"
    assert in_process.summary.trajectory_sha256 == digest(first_run.stdout)


def test_ctrl_c_leaves_no_process_and_no_shared_memory_file() -> None:
    before = shm_files()
    proc = start_up("--max-sim-time", "100000")
    wait_for_planner(proc)
    children = descendants(proc.pid)
    assert len(children) >= 6
    proc.send_signal(signal.SIGINT)
    rest = proc.communicate(timeout=60)[0]
    assert proc.returncode == 130, rest[-2000:]
    alive = {pid for pid in children if Path(f"/proc/{pid}").exists() and not zombie(pid)}
    assert not alive, f"left behind: {alive}"
    assert shm_files() <= before


def descendants(pid: int) -> set[int]:
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        parent = frontier.pop()
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == parent:
                child = int(stat.parent.name)
                if child not in found:
                    found.add(child)
                    frontier.add(child)
    return found


def zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return False


def test_help_documents_the_options() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "services.launcher.cli", "up", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for option in ("--clock", "--seed", "--mission", "--house", "--only"):
        assert option in out


def test_garbage_on_the_bus_is_counted_and_the_run_goes_on() -> None:
    import asyncio

    from common import codec, keys
    from common.bus.zenoh_bus import open_bus
    from common.msgs import Health
    from common.settings import BusParams

    port = free_port()
    # Seed 0: the default episode, accomplished without garbage (seed 2 now ends
    # INFEASIBLE without any garbage: the robot stands still from 31.5 s, a known failure).
    proc = start_up("--seed", "0", port=port)
    wait_for_planner(proc)

    async def vandalise() -> None:
        # Until mapping's own health report counts the garbage: a fresh zenoh session
        # learns where the subscribers are asynchronously, so early puts may go nowhere.
        bus = await open_bus(BusParams(connect=(f"tcp/127.0.0.1:{port}",)))
        health = bus.subscribe(keys.health("robot1", "mapping"))
        try:
            async with asyncio.timeout(60):
                while True:
                    for key in (keys.scan("robot1"), keys.pose("robot1")):
                        await bus.publish(key, b"\x92\xa5bogus\x01")
                        await bus.publish(key, b"")
                    try:
                        sample = await asyncio.wait_for(health.__anext__(), 0.2)
                    except TimeoutError:
                        continue
                    if codec.decode(sample.payload, Health).counters.get("malformed", 0):
                        return
        finally:
            await bus.close()

    asyncio.run(vandalise())
    rest = proc.communicate(timeout=240)[0]
    assert proc.returncode == 0, rest[-3000:]
    assert "outcome     ACCEPTED" in rest
    assert re.search(r"^  mapping .*malformed [1-9]", rest, re.M), rest[-2000:]


def test_a_dead_vlm_degrades_perception_not_the_run() -> None:
    run = coexplore_up("--vlm-url", f"http://127.0.0.1:{free_port()}/v1")
    assert run.returncode == 1, run.stdout[-3000:]
    assert "outcome     INFEASIBLE" in run.stdout
    assert re.search(r"^  perception\s+degraded", run.stdout, re.M), run.stdout[-2000:]
    # The summary says why the robot was blind.
    assert re.search(r"^  vlm\s+UNREACHABLE \(http://127\.0\.0\.1:\d+/v1\)", run.stdout, re.M), (
        run.stdout[-2000:]
    )


def test_a_bad_mission_is_rejected_before_anything_starts(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nformula: F(fridge & )\natoms:\n  fridge: {object: fridge}\n")
    run = coexplore_up("--mission", str(bad), timeout_s=30)
    assert run.returncode == 2
    assert f"{bad}:2:" in run.stderr and "^" in run.stderr
    assert "started" not in run.stdout


def test_split_across_two_launchers_gives_the_same_episode(one_process_digest: str) -> None:
    """`--only` on two "machines" (two launchers sharing one router), as in the README."""
    port, vlm_port = free_port(), free_port()
    robot = start_up(
        "--only",
        "router,vlm_stub,sim_bridge,mapping,mission,planner",
        "--quiet",
        port=port,
        vlm_port=vlm_port,
    )
    try:
        gpu_box = coexplore_up(
            "--only",
            "perception",
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--vlm-url",
            f"http://127.0.0.1:{vlm_port}/v1",
        )
    finally:
        robot_out = robot.communicate(timeout=120)[0]
    assert robot.returncode == 0, robot_out[-3000:]
    assert gpu_box.returncode == 0, gpu_box.stdout[-3000:]
    assert digest(robot_out) == digest(gpu_box.stdout) == one_process_digest


def _gone(pid: int) -> bool:
    """Whether ``pid`` has exited (a zombie waiting for its new parent counts)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state in ("Z", "X")


def test_sigkill_of_the_launcher_leaves_no_service_running() -> None:
    proc = start_up("--clock", "realtime")
    assert proc.stdout is not None
    pids: dict[str, int] = {}
    for line in proc.stdout:
        match = re.match(r"(\w+)\s+\| started: .* \(pid (\d+)\)", line)
        if match:
            pids[match.group(1)] = int(match.group(2))
            if match.group(1) == "planner":
                break
    assert "sim_bridge" in pids, pids
    proc.kill()
    proc.wait()
    proc.stdout.close()
    killed = time.monotonic()
    deadline = killed + 20.0
    while time.monotonic() < deadline and not all(_gone(p) for p in pids.values()):
        time.sleep(0.2)  # polling for the exits, which come from the services themselves
    left = [name for name, pid in pids.items() if not _gone(pid)]
    for pid in pids.values():
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    assert not left, f"still running {time.monotonic() - killed:.0f} s after the kill: {left}"
    print(f"every service gone {time.monotonic() - killed:.1f} s after SIGKILL of the launcher")


def test_a_run_never_joins_a_router_it_did_not_start() -> None:
    """Someone else's router on the port: refused with the holder and --port named."""
    port, vlm_port = free_port(), free_port()
    other = start_up("--only", "router", "--quiet", port=port, vlm_port=vlm_port)
    try:
        deadline = time.monotonic() + 30
        import socket

        while time.monotonic() < deadline:
            with socket.socket() as sock:
                if sock.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)  # waiting for the other router to listen
        run = subprocess.run(
            [sys.executable, "-m", "services.launcher.cli", "up", "--port", str(port)],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
    finally:
        other.send_signal(signal.SIGINT)
        other.communicate(timeout=60)
    assert run.returncode == 2, run.stdout[-2000:] + run.stderr[-2000:]
    assert f"port {port} on 127.0.0.1 is taken by pid" in run.stderr
    assert "services.router" in run.stderr and "--port PORT" in run.stderr
    assert "started" not in run.stdout
