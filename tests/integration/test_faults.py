"""Faults in a running episode (``coexplore up``, real processes over zenoh): kill -9 of
each service in turn, the router included; the supervisor starts each again, it joins the
running episode and resumes its state, and the mission is still accomplished. The
simulator itself cannot be restarted (its world is not persisted): the run says so."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.integration.test_bring_up import REPO, free_port, start_up

pytestmark = [pytest.mark.e2e, pytest.mark.zenoh, pytest.mark.slow]

STARTED = re.compile(r"^(\w+)\s+\| started: .* \(pid (\d+)\)$")


class Launcher:
    """``coexplore up`` in the background; its output read line by line as it comes."""

    def __init__(
        self,
        state_dir: Path,
        *extra: str,
        netns: str | None = None,
        port: int | None = None,
        vlm_port: int | None = None,
    ) -> None:
        self.state_dir = state_dir
        self.proc = start_up(
            "--state-dir", str(state_dir), *extra, port=port, vlm_port=vlm_port, netns=netns
        )
        self.lines: list[str] = []
        self.pids: dict[str, int] = {}
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            line = raw.rstrip("\n")
            with self._changed:
                self.lines.append(line)
                match = STARTED.match(line)
                if match:
                    self.pids[match.group(1)] = int(match.group(2))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    def wait_line(self, pattern: str, after: int = 0, timeout_s: float = 120.0) -> int:
        """Index of the first output line from ``after`` on that matches ``pattern``."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                for i in range(after, len(self.lines)):
                    if regex.search(self.lines[i]):
                        return i
                left = deadline - time.monotonic()
                if left <= 0 or not self._reader.is_alive():
                    tail = "\n".join(self.lines[-40:])
                    raise AssertionError(f"no line matching {pattern!r}; output ends:\n{tail}")
                self._changed.wait(left)

    def sim_time_s(self) -> float:
        """The mission's own clock, from its state file (-1 before its first tick)."""
        try:
            state = json.loads((self.state_dir / "mission_robot1.json").read_text())
        except (OSError, ValueError):
            return -1.0
        stamp = state["monitor"]["stamp_s"]
        return float(stamp) if stamp is not None else -1.0

    def wait_sim_time(self, at_least_s: float, timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        while self.sim_time_s() < at_least_s:
            assert self.proc.poll() is None, "\n".join(self.lines[-40:])
            assert time.monotonic() < deadline, f"sim time stuck at {self.sim_time_s()}"
            # The state file is polled: the mission writes it every tick, it signals nothing.
            threading.Event().wait(0.2)

    def wait_file(self, name: str, timeout_s: float = 60.0) -> None:
        """Until ``name`` exists in the state directory (polled: files signal nothing)."""
        deadline = time.monotonic() + timeout_s
        while not (self.state_dir / name).exists():
            assert time.monotonic() < deadline, f"{name} never written"
            threading.Event().wait(0.2)

    def kill(self, service: str) -> int:
        """kill -9 the service's current process; the output index at that moment."""
        with self._changed:
            pid, mark = self.pids[service], len(self.lines)
        os.kill(pid, signal.SIGKILL)
        return mark

    def finish(self, timeout_s: float = 240.0) -> str:
        self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=10)
        return "\n".join(self.lines)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            self.proc.wait(timeout=60)
        self._reader.join(timeout=10)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


#: What each restarted service logs once it has resumed and joined.
RESUMED = {
    "mapping": r"^mapping .*resumed the map",
    "perception": r"^perception .*resumed the scene graph",
    "mission": r"^mission .*resumed mission",
    "planner": r"^planner .*resumed the planner's memory",
}


def test_kill_9_of_every_service_in_turn_and_the_mission_is_still_accomplished(
    tmp_path: Path,
) -> None:
    up = Launcher(tmp_path)
    try:
        up.wait_line(r"^planner\s+\| started")
        at_s = 3.0
        recovery_s: dict[str, float] = {}
        for victim in ("mapping", "perception", "mission", "planner", "router", "vlm_stub"):
            up.wait_sim_time(at_s)
            killed = time.monotonic()
            mark = up.kill(victim)
            up.wait_line(rf"^{victim}\s+\| killed by SIGKILL: starting it again", mark)
            restarted = up.wait_line(rf"^{victim}\s+\| started", mark)
            if victim in RESUMED:
                up.wait_line(rf"^{victim}\s.*joining the running episode at tick", restarted)
                up.wait_line(RESUMED[victim], restarted)
            elif victim == "router":
                up.wait_line(r"^router\s.*zenoh router listening", restarted)
            recovery_s[victim] = time.monotonic() - killed
            at_s = up.sim_time_s() + 3.0
        # Kill to back in the episode (joined and resumed) [s of wall time], for the record.
        print("recovery after kill -9:", {k: round(v, 1) for k, v in recovery_s.items()})
        output = up.finish()
    finally:
        up.close()
    assert up.proc.returncode == 0, output[-4000:]
    assert "outcome     ACCEPTED" in output and "truth       SATISFIED" in output
    for victim in ("mapping", "perception", "mission", "planner", "router", "vlm_stub"):
        assert re.search(rf"restarted   {victim} x1: killed by SIGKILL at", output), victim
    assert "failure" not in output.split("=" * 64)[-2]


def test_a_dead_simulator_ends_the_run_and_the_summary_says_why(tmp_path: Path) -> None:
    up = Launcher(tmp_path)
    try:
        up.wait_line(r"^planner\s+\| started")
        up.wait_sim_time(2.0)
        up.kill("sim_bridge")
        output = up.finish()
    finally:
        up.close()
    assert up.proc.returncode == 3, output[-3000:]
    assert re.search(
        r"failure     sim_bridge killed by SIGKILL: not restarted, the simulated world", output
    ), output[-3000:]


def test_in_real_time_killed_services_come_back_and_the_mission_is_accomplished(
    tmp_path: Path,
) -> None:
    up = Launcher(tmp_path, "--clock", "realtime", "--rate", "3", "--seed", "1")
    try:
        up.wait_line(r"^planner\s+\| started")
        for victim, state in (
            ("planner", "planner_robot1.state"),
            ("mission", "mission_robot1.json"),
        ):
            # In real time the clock does not wait for a service: kill it once it has
            # saved its state, a few seconds of sim time into its work.
            up.wait_sim_time(up.sim_time_s() + 5.0)
            up.wait_file(state)
            mark = up.kill(victim)
            restarted = up.wait_line(rf"^{victim}\s+\| started", mark)
            up.wait_line(RESUMED[victim], restarted)
        output = up.finish()
    finally:
        up.close()
    assert up.proc.returncode == 0, output[-3000:]
    assert "clock realtime" in output and "outcome     ACCEPTED" in output
    assert "restarted   planner x1: killed by SIGKILL" in output
    assert "restarted   mission x1: killed by SIGKILL" in output
    assert "a new episode" not in output  # both resumed on the robot's clock


def _vlm_stub(port: int) -> subprocess.Popen[str]:
    """A VLM stub process on ``port`` (the user's "real" VLM server, outside the run)."""
    return subprocess.Popen(
        [sys.executable, "-m", "services.vlm_stub", "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        text=True,
    )


def test_a_vlm_down_for_20_s_and_back_the_mission_completes_and_the_summary_says_so(
    tmp_path: Path,
) -> None:
    vlm_port = free_port()
    url = f"http://127.0.0.1:{vlm_port}/v1"
    server = _vlm_stub(vlm_port)
    up = Launcher(tmp_path, "--vlm-url", url)
    outage_s = 20.0
    try:
        up.wait_line(r"^planner\s+\| started")
        up.wait_sim_time(1.0)
        server.kill()
        server.wait()
        # The fault itself: the server stays down this long [s of wall time], then the
        # same server comes back on the same port.
        threading.Event().wait(outage_s)
        server = _vlm_stub(vlm_port)
        output = up.finish()
    finally:
        up.close()
        server.kill()
        server.wait()
    summary = output.split("=" * 64)[-2]
    assert up.proc.returncode == 0, output[-4000:]
    assert "outcome     ACCEPTED" in summary and "truth       SATISFIED" in summary, summary
    match = re.search(
        rf"^  vlm         RECOVERED \({re.escape(url)}\): 1 outage, ([\d.]+) s sim time; "
        r"\d+ questions failed, \d+ not asked",
        summary,
        re.M,
    )
    assert match, summary
    # In lockstep the outage is measured on the episode's clock: the robot was blind for
    # part of the episode, not all of it.
    sim_time_s = float(re.search(r"sim time    ([\d.]+) s", summary).group(1))  # type: ignore[union-attr]
    assert 1.0 <= float(match.group(1)) < sim_time_s, summary
