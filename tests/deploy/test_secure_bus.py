"""deploy/zenoh/robot_secure.json5 as written: TLS with a CA and a leaf it signed (made
here with openssl, never committed), user/password authentication, and an access
control list under which the GPU box's perception session can publish what perception
produces but never a navigation goal, and cannot set the mission."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from common import codec, keys
from common.bus.base import BusError
from common.bus.zenoh_bus import ZenohBus, make_config
from common.msgs import Ack, Header, NavGoal, NDArray, Pose2D, SceneGraph
from common.settings import BusParams
from tests.conftest import free_port

pytestmark = [
    pytest.mark.zenoh,
    pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command"),
]

ZENOH = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
ROBOT = "robot1"
PASSWORDS = {"robot": "robot-pw-7f3a", "perception": "perception-pw-91c2"}


@dataclass(frozen=True)
class Pki:
    dir: Path
    ca: Path
    leaf: Path
    leaf_key: Path
    users: Path


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Pki:
    """A CA and a leaf for localhost signed by it (rustls refuses a self-signed leaf
    used as its own CA), and the users' passwords."""
    d = tmp_path_factory.mktemp("pki")
    _openssl(
        "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
        "-keyout", "ca-key.pem", "-out", "ca.pem", "-subj", "/CN=coexplore test CA",
        "-addext", "basicConstraints=critical,CA:TRUE",
        "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        cwd=d,
    )  # fmt: skip
    _openssl(
        "req", "-newkey", "rsa:2048", "-nodes", "-keyout", "robot-key.pem",
        "-out", "robot.csr", "-subj", "/CN=localhost",
        cwd=d,
    )  # fmt: skip
    (d / "leaf.ext").write_text(
        "basicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\n"
        "extendedKeyUsage=serverAuth\nsubjectAltName=DNS:localhost,IP:127.0.0.1\n"
    )
    _openssl(
        "x509", "-req", "-in", "robot.csr", "-CA", "ca.pem", "-CAkey", "ca-key.pem",
        "-CAcreateserial", "-out", "robot.pem", "-days", "1", "-extfile", "leaf.ext",
        cwd=d,
    )  # fmt: skip
    users = d / "users.txt"
    users.write_text("".join(f"{u}:{p}\n" for u, p in PASSWORDS.items()))
    return Pki(d, d / "ca.pem", d / "robot.pem", d / "robot-key.pem", users)


def _config(file: str, overrides: dict[str, object]) -> zenoh.Config:
    """The committed configuration with this machine's paths, port and passwords."""
    mode = "router" if "robot_secure" in file else "client"
    conf = make_config(BusParams(mode=mode, config_file=str(ZENOH / file)))
    for key, value in overrides.items():
        conf.insert_json5(key, json.dumps(value))
    return conf


def _router(pki: Pki, *, acl: bool) -> tuple[int, zenoh.Session]:
    port = free_port()
    conf = _config(
        "robot_secure.json5",
        {
            "listen/endpoints": [f"tls/127.0.0.1:{port}"],
            "transport/link/tls/listen_certificate": str(pki.leaf),
            "transport/link/tls/listen_private_key": str(pki.leaf_key),
            "transport/link/tls/root_ca_certificate": str(pki.ca),
            "transport/auth/usrpwd/dictionary_file": str(pki.users),
            "access_control/enabled": acl,
        },
    )
    return port, zenoh.open(conf)


@pytest.fixture(scope="module")
def secure_router(pki: Pki) -> Iterator[int]:
    port, session = _router(pki, acl=True)
    try:
        yield port
    finally:
        session.close()  # type: ignore[no-untyped-call]


async def _client(
    file: str, port: int, pki: Pki, *, user: str | None, password: str | None = None
) -> ZenohBus:
    overrides: dict[str, object] = {
        "connect/endpoints": [f"tls/localhost:{port}"],
        "transport/link/tls/root_ca_certificate": str(pki.ca),
        "connect/timeout_ms": 3000,
    }
    if user is not None:
        overrides["transport/auth/usrpwd/user"] = user
        overrides["transport/auth/usrpwd/password"] = password or PASSWORDS[user]
    conf = _config(file, overrides)
    if user is None:
        conf.insert_json5("transport/auth/usrpwd", "{}")
    try:
        session = await asyncio.to_thread(zenoh.open, conf)
    except zenoh.ZError as exc:
        raise BusError(str(exc)) from exc
    return ZenohBus(session, BusParams())


@pytest.fixture
async def robot_bus(secure_router: int, pki: Pki) -> AsyncIterator[ZenohBus]:
    bus = await _client("robot_services_secure.json5", secure_router, pki, user="robot")
    yield bus
    await bus.close()


@pytest.fixture
async def gpu_bus(secure_router: int, pki: Pki) -> AsyncIterator[ZenohBus]:
    bus = await _client("gpu_box_secure.json5", secure_router, pki, user="perception")
    yield bus
    await bus.close()


async def test_a_session_without_credentials_or_with_a_wrong_password_is_refused(
    secure_router: int, pki: Pki
) -> None:
    with pytest.raises(BusError):
        await _client("gpu_box_secure.json5", secure_router, pki, user=None)
    with pytest.raises(BusError):
        await _client("gpu_box_secure.json5", secure_router, pki, user="perception", password="x")


async def test_a_plain_tcp_client_cannot_reach_the_tls_router(secure_router: int) -> None:
    conf = make_config(
        BusParams(connect=(f"tcp/127.0.0.1:{secure_router}",), connect_timeout_s=2.0)
    )
    with pytest.raises(zenoh.ZError):
        await asyncio.to_thread(zenoh.open, conf)


def _goal(x_m: float) -> NavGoal:
    header = Header(robot_id=ROBOT, stamp_s=0.0, seq=0)
    return NavGoal(
        header=header,
        goal_id=1,
        goal=Pose2D(x_m=x_m, y_m=0.0, yaw_rad=0.0),
        path_xy_m=NDArray.from_array([[x_m, 0.0]]),
    )


async def test_perception_may_publish_its_scene_graph_but_never_a_goal_or_a_mission(
    robot_bus: ZenohBus, gpu_bus: ZenohBus
) -> None:
    goals = robot_bus.subscribe(keys.nav_goal(ROBOT))
    graphs = robot_bus.subscribe(keys.scene_graph(ROBOT))
    calls: list[bytes] = []

    async def set_mission(payload: bytes) -> bytes:
        calls.append(payload)
        return codec.encode(Ack(ok=True, detail="set"))

    await robot_bus.serve(keys.mission_set(ROBOT), set_mission)
    # Declarations propagate through the router: the robot's own goal proves the path.
    await robot_bus.publish(keys.nav_goal(ROBOT), codec.encode(_goal(1.0)))
    first = await asyncio.wait_for(goals.__anext__(), 10)
    assert codec.decode(first.payload, NavGoal).goal.x_m == 1.0

    graph = SceneGraph(header=Header(robot_id=ROBOT, stamp_s=0.0, seq=0), objects=(), rooms=())
    # The denied goal goes first on the same link as the allowed graph that follows it.
    await gpu_bus.publish(keys.nav_goal(ROBOT), codec.encode(_goal(99.0)))
    for _ in range(50):
        await gpu_bus.publish(keys.scene_graph(ROBOT), codec.encode(graph))
        try:
            received = await asyncio.wait_for(graphs.__anext__(), 0.2)
            break
        except TimeoutError:
            continue  # the GPU box's publisher declaration is still on its way
    else:
        pytest.fail("the perception session's scene graph never arrived")
    assert codec.decode(received.payload, SceneGraph) == graph
    assert goals.inbox.get_nowait() is None, "the GPU box moved the robot"

    with pytest.raises(BusError):
        await gpu_bus.request(keys.mission_set(ROBOT), b"G !sofa", timeout_s=2.0)
    assert calls == []
    reply = await robot_bus.request(keys.mission_set(ROBOT), b"ok", timeout_s=5.0)
    assert codec.decode(reply, Ack).ok and calls == [b"ok"]
    assert goals.inbox.get_nowait() is None


async def test_without_the_access_control_the_same_goal_would_move_the_robot(pki: Pki) -> None:
    """The attack the list stops: with it disabled, the GPU box's goal arrives."""
    port, session = _router(pki, acl=False)
    robot = await _client("robot_services_secure.json5", port, pki, user="robot")
    gpu = await _client("gpu_box_secure.json5", port, pki, user="perception")
    try:
        goals = robot.subscribe(keys.nav_goal(ROBOT))
        for _ in range(50):
            await gpu.publish(keys.nav_goal(ROBOT), codec.encode(_goal(99.0)))
            try:
                forged = await asyncio.wait_for(goals.__anext__(), 0.2)
                break
            except TimeoutError:
                continue
        else:
            pytest.fail("no goal arrived even without access control")
        assert codec.decode(forged.payload, NavGoal).goal.x_m == 99.0
    finally:
        await gpu.close()
        await robot.close()
        session.close()  # type: ignore[no-untyped-call]
