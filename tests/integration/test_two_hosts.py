"""The stack as two hosts on one machine (README "Across machines"): two network
namespaces joined by a veth pair, a zenoh router in each; perception and the VLM on the
"GPU box", the simulator, mapping, mission and planner on the "robot". The episode is the
one a single process gives (same trajectory digest), also when the link between the two
is cut for 15 s mid-episode, and with 20 % loss and 100 ms delay on what the robot sends
(``tc netem``, or where the kernel has none nftables and a delaying relay). Needs root
and ``ip netns`` (CI runs as root); skipped with the reason elsewhere."""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.integration.test_bring_up import REPO, digest
from tests.integration.test_faults import Launcher

pytestmark = [pytest.mark.e2e, pytest.mark.zenoh, pytest.mark.slow]

PORT = 7447
VLM_PORT = 8901


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=False)


@dataclass(frozen=True)
class Hosts:
    robot: str
    gpu: str
    robot_if: str
    gpu_if: str
    robot_addr: str
    gpu_addr: str

    def run(self, netns: str, argv: list[str], **kw: object) -> subprocess.Popen[str]:
        return subprocess.Popen(["ip", "netns", "exec", netns, *argv], **kw)  # type: ignore[call-overload, no-any-return]


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 (ip netns): CI runs as root")
    tag = secrets.token_hex(3)
    robot, gpu = f"cxr{tag}", f"cxg{tag}"
    made: list[str] = []
    try:
        for name in (robot, gpu):
            result = _ip("netns", "add", name)
            if result.returncode != 0:
                pytest.skip(f"network namespaces unavailable here: {result.stderr.strip()}")
            made.append(name)
        r_if, g_if = f"vr{tag}", f"vg{tag}"
        octet = int(tag[:2], 16) % 200 + 20
        r_addr, g_addr = f"10.{octet}.77.1", f"10.{octet}.77.2"
        for args in (
            ("link", "add", r_if, "type", "veth", "peer", "name", g_if),
            ("link", "set", r_if, "netns", robot),
            ("link", "set", g_if, "netns", gpu),
            ("-n", robot, "addr", "add", f"{r_addr}/24", "dev", r_if),
            ("-n", gpu, "addr", "add", f"{g_addr}/24", "dev", g_if),
            ("-n", robot, "link", "set", r_if, "up"),
            ("-n", gpu, "link", "set", g_if, "up"),
            ("-n", robot, "link", "set", "lo", "up"),
            ("-n", gpu, "link", "set", "lo", "up"),
        ):
            result = _ip(*args)
            assert result.returncode == 0, f"ip {' '.join(args)}: {result.stderr}"
        yield Hosts(robot, gpu, r_if, g_if, r_addr, g_addr)
    finally:
        for name in made:
            _ip("netns", "del", name)


class TwoHosts:
    """The robot's launcher and the GPU box's router and launcher, each in its netns."""

    def __init__(self, hosts: Hosts, tmp: Path, robot_port: int = PORT) -> None:
        """``robot_port``: where the GPU box's router reaches the robot (a relay's port)."""
        self.hosts = hosts
        gpu_router = tmp / "gpu_router.json5"
        # The GPU box's router: local services reach it on loopback; it reaches the robot.
        gpu_router.write_text(
            f"{{ mode: 'router', listen: {{ endpoints: ['tcp/127.0.0.1:{PORT}'] }},"
            f" connect: {{ endpoints: ['tcp/{hosts.robot_addr}:{robot_port}'] }},"
            " scouting: { multicast: { enabled: false } } }"
        )
        self.robot = Launcher(
            tmp / "robot_state",
            "--only",
            "router,sim_bridge,mapping,mission,planner",
            "--listen-all",
            "--episode",
            "twohosts",
            netns=hosts.robot,
            port=PORT,
        )
        self.router = hosts.run(
            hosts.gpu,
            [sys.executable, "-m", "services.router", "--config", str(gpu_router)],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.gpu = Launcher(
            tmp / "gpu_state",
            "--only",
            "vlm_stub,perception",
            "--connect",
            f"tcp/127.0.0.1:{PORT}",
            "--episode",
            "twohosts",
            netns=hosts.gpu,
            port=PORT,
            vlm_port=VLM_PORT,
        )

    def finish(self, timeout_s: float = 240.0) -> tuple[str, str]:
        return self.robot.finish(timeout_s), self.gpu.finish(timeout_s)

    def close(self) -> None:
        self.gpu.close()
        self.robot.close()
        if self.router.poll() is None:
            self.router.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.router.wait(timeout=30)
        if self.router.poll() is None:
            self.router.kill()
            self.router.wait()


def _check(robot_out: str, gpu_out: str, expected: str) -> None:
    assert "outcome     ACCEPTED" in robot_out, robot_out[-3000:]
    assert digest(robot_out) == expected, robot_out[-3000:]
    assert digest(gpu_out) == expected, gpu_out[-3000:]


def test_perception_on_another_host_through_a_link_cut_and_a_stall_gives_the_same_episode(
    hosts: Hosts, tmp_path: Path, one_process_digest: str
) -> None:
    """The link between the hosts is cut for 15 s, later perception is stopped (SIGSTOP)
    for 10 s: lockstep waits through both and the episode is the one-process one."""
    run = TwoHosts(hosts, tmp_path)
    try:
        run.robot.wait_sim_time(10.0)
        assert _ip("-n", hosts.robot, "link", "set", hosts.robot_if, "down").returncode == 0
        # The outage itself lasts 15 s of wall time (the fault being injected).
        threading.Event().wait(15.0)
        assert _ip("-n", hosts.robot, "link", "set", hosts.robot_if, "up").returncode == 0
        run.robot.wait_sim_time(run.robot.sim_time_s() + 5.0)
        perception = run.gpu.pids["perception"]
        os.kill(perception, signal.SIGSTOP)
        threading.Event().wait(10.0)  # the stall, as above
        os.kill(perception, signal.SIGCONT)
        robot_out, gpu_out = run.finish()
    finally:
        run.close()
    _check(robot_out, gpu_out, one_process_digest)
    # The episode really waited through both faults, and nothing was restarted.
    match = re.search(r"episode wall ([0-9.]+) s", robot_out)
    assert match and float(match.group(1)) >= 25.0, robot_out[-2000:]
    assert "restarted" not in robot_out + gpu_out


RELAY_PORT = 7448


def _netns(netns: str, *argv: str) -> subprocess.CompletedProcess[str]:
    return _ip("netns", "exec", netns, *argv)


@contextlib.contextmanager
def _lossy_link(hosts: Hosts) -> Iterator[tuple[int, str]]:
    """20 % loss and 100 ms delay on what the robot sends the GPU box: ``tc netem`` where
    the kernel has it; else an nftables rule dropping 20 % of the robot's packets on the
    link and a relay on the robot delaying its bytes by 100 ms. Yields the port the GPU
    box's router connects to, and how the link was made; skips when neither works."""
    netem = _netns(
        hosts.robot, "tc", "qdisc", "add", "dev", hosts.robot_if, "root", "netem",
        "loss", "20%", "delay", "100ms",
    )  # fmt: skip
    if netem.returncode == 0:
        yield PORT, "netem"
        return
    if shutil.which("nft") is None:
        pytest.skip(f"no netem here ({netem.stderr.strip()}) and no nft (Debian nftables)")
    for rule in (
        ("add", "table", "inet", "lossy"),
        ("add", "chain", "inet", "lossy", "out", "{ type filter hook output priority 0; }"),
        ("add", "rule", "inet", "lossy", "out", "oifname", hosts.robot_if,
         "numgen", "random", "mod", "100", "<", "20", "counter", "drop"),
    ):  # fmt: skip
        nft = _netns(hosts.robot, "nft", *rule)
        if nft.returncode != 0:
            pytest.skip(f"no netem ({netem.stderr.strip()}) and nftables refused: {nft.stderr}")
    relay = hosts.run(
        hosts.robot,
        [
            sys.executable, str(Path(__file__).with_name("delay_relay.py")),
            hosts.robot_addr, str(RELAY_PORT), "127.0.0.1", str(PORT), "0.1", "0",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        assert relay.stdout is not None and relay.stdout.readline().strip() == "listening"
        yield RELAY_PORT, "nftables and a delaying relay"
        dropped = _netns(hosts.robot, "nft", "list", "table", "inet", "lossy").stdout
        match = re.search(r"counter packets (\d+)", dropped)
        # The fault was really there: packets were dropped on the way.
        assert match and int(match.group(1)) > 0, dropped
        print(f"lossy link: {match.group(1)} packets dropped")
    finally:
        relay.terminate()
        rest = relay.communicate(timeout=10)[0]
    # The robot's traffic really went through the relay (not to its router directly).
    relayed = re.search(r"relayed (\d+) bytes", rest)
    assert relayed and int(relayed.group(1)) > 1_000_000, rest
    print(f"delaying relay: {relayed.group(1)} bytes")


def test_loss_and_delay_on_the_link_change_nothing(
    hosts: Hosts, tmp_path: Path, one_process_digest: str
) -> None:
    with _lossy_link(hosts) as (robot_port, how):
        run = TwoHosts(hosts, tmp_path, robot_port)
        try:
            robot_out, gpu_out = run.finish(timeout_s=900)
        finally:
            run.close()
        wall = re.search(r"episode wall [0-9.]+ s", robot_out)
        print(f"20 % loss, 100 ms delay ({how}): {wall.group(0) if wall else robot_out[-2000:]}")
    _check(robot_out, gpu_out, one_process_digest)
