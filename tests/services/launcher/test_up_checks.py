"""`coexplore up` checks its options, files, settings and ports before anything starts:
one clear line on stderr, exit 2, no process started."""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from common.msgs import EpisodeSummary, Header, Health
from common.world.load import check_house_file
from services.launcher.ports import port_holder
from services.launcher.up import Launcher, build_parser, main

HOUSE_JSON = (
    Path(__file__).resolve().parents[2] / "common" / "world" / "data" / ("procthor_train_1.json")
)


def _up(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["--quiet", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--rate", "-2"], "--rate -2: must lie in (0, 100]"),
        (["--rate", "0"], "--rate 0: must lie in (0, 100]"),
        (["--rate", "nan"], "--rate nan"),
        (["--seed", "-1"], "--seed -1: must lie in [0,"),
        (["--max-sim-time", "0"], "--max-sim-time 0"),
        (["--port", "70000"], "--port 70000"),
        (["--robot", "a/b"], "--robot 'a/b'"),
        (["--house-seed", "-3"], "--house-seed -3"),
        (["--connect", "localhost"], "--connect 'localhost'"),
    ],
)
def test_bad_options_exit_2_in_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    code, out, err = _up(capsys, *argv)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert "started" not in out and "Traceback" not in err


def _house(tmp_path: Path, data: object, raw: str | None = None) -> str:
    path = tmp_path / f"house{len(list(tmp_path.iterdir()))}.json"
    path.write_text(raw if raw is not None else json.dumps(data))
    return str(path)


def test_bad_house_files_exit_2_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = json.loads(HOUSE_JSON.read_text())
    far = json.loads(HOUSE_JSON.read_text())
    far["rooms"][0]["floorPolygon"][0]["x"] = 1e6
    nan = json.loads(HOUSE_JSON.read_text())
    nan["rooms"][0]["floorPolygon"][0]["z"] = float("nan")
    broken_wall = json.loads(HOUSE_JSON.read_text())
    broken_wall["walls"][0]["polygon"] = [{"x": 0}]
    cases = [
        (_house(tmp_path, None, raw="{not json"), "not JSON"),
        (_house(tmp_path, [1, 2]), "top level is not an object"),
        (_house(tmp_path, {"rooms": []}), "no 'rooms' list"),
        (_house(tmp_path, {**good, "rooms": [{"id": "room|1"}]}), "needs 'id', 'roomType'"),
        (_house(tmp_path, far), "span"),
        (_house(tmp_path, nan), "not finite"),
        (_house(tmp_path, broken_wall), "not a valid ProcTHOR house"),
    ]
    for path, needle in cases:
        code, out, err = _up(capsys, "--house", path)
        assert code == 2, (needle, err)
        assert needle in err and "--house" in err and len(err.strip().splitlines()) == 1, err
        assert "started" not in out
    assert check_house_file(HOUSE_JSON).rooms


def test_a_bad_settings_override_fails_before_the_services(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COEXPLORE_CLOCK__DT_S", "-1")
    code, out, err = _up(capsys)
    assert "started" not in out
    assert code == 2
    assert "settings clock.dt_s" in err and len(err.strip().splitlines()) == 1, err
    assert os.environ["COEXPLORE_CLOCK__DT_S"] == "-1"  # the environment is restored


@pytest.fixture
def taken_port() -> Iterator[int]:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield sock.getsockname()[1]


def test_a_taken_router_port_names_the_holder_and_the_option(
    capsys: pytest.CaptureFixture[str], taken_port: int
) -> None:
    holder = port_holder(taken_port)
    assert holder is not None and holder.startswith(f"pid {os.getpid()} ")
    code, out, err = _up(capsys, "--port", str(taken_port))
    assert code == 2
    assert f"port {taken_port} on 127.0.0.1 is taken by pid {os.getpid()}" in err
    assert "--port PORT" in err and "--connect" in err
    assert "started" not in out


def test_a_taken_vlm_port_is_refused_too(
    capsys: pytest.CaptureFixture[str], taken_port: int
) -> None:
    code, _, err = _up(capsys, "--vlm-port", str(taken_port), "--port", str(_free_port()))
    assert code == 2 and "--vlm-port PORT" in err


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _health(service: str, counters: dict[str, int], detail: str = "") -> Health:
    header = Header(robot_id="robot1", stamp_s=1.0, seq=0, episode="e1")
    return Health(
        header=header, service=service, status="degraded", detail=detail, counters=counters
    )


def test_the_summary_names_the_mission_that_ran_and_a_vlm_that_was_down(
    capsys: pytest.CaptureFixture[str],
) -> None:
    launcher = Launcher(build_parser().parse_args(["--vlm-url", "http://127.0.0.1:9/v1"]))
    launcher.args.episode = "e1"
    launcher.summary = EpisodeSummary(
        header=Header(robot_id="robot1", stamp_s=20.0, seq=0, episode="e1"),
        outcome="accepted",
        sim_time_s=20.0,
        wall_time_s=2.0,
        distance_m=3.0,
        coverage=0.5,
        mission_name="avoid the sofa",
        formula="G !sofa",
    )
    launcher.health["perception"] = _health(
        "perception",
        {"vlm_errors": 4, "connection_errors": 12, "breaker_rejected": 9},
        "VLM breaker open: connection error",
    )
    launcher._print_summary(3.0)
    out = capsys.readouterr().out
    assert "  episode     e1" in out
    assert "  mission     avoid the sofa   G !sofa" in out
    assert "  vlm         UNREACHABLE (http://127.0.0.1:9/v1): 4 questions failed, 9 not asked" in (
        out
    )


def test_messages_of_another_episode_are_not_the_summary() -> None:
    launcher = Launcher(build_parser().parse_args([]))
    launcher.args.episode = "mine"
    assert launcher._ours("mine") and launcher._ours("")
    assert not launcher._ours("an-orphan")


@pytest.mark.parametrize(
    ("counters", "expected"),
    [
        (
            {
                "vlm_errors": 9,
                "connection_errors": 27,
                "breaker_rejected": 14,
                "vlm_outages": 1,
                "vlm_outage_ms": 20_430,
                "vlm_outage_longest_ms": 20_430,
                "vlm_down": 0,
            },
            "  vlm         RECOVERED (the VLM stub): 1 outage, 20.4 s sim time; "
            "9 questions failed, 14 not asked",
        ),
        (
            {
                "vlm_errors": 12,
                "timeouts": 12,
                "breaker_rejected": 3,
                "vlm_outages": 2,
                "vlm_outage_ms": 31_000,
                "vlm_outage_longest_ms": 25_500,
                "vlm_down": 1,
            },
            "  vlm         FAILING (the VLM stub): 2 outages, 31.0 s sim time in all (longest "
            "25.5 s); 12 questions failed, 3 not asked",
        ),
    ],
)
def test_the_summary_reports_vlm_outages_and_whether_it_came_back(
    capsys: pytest.CaptureFixture[str], counters: dict[str, int], expected: str
) -> None:
    launcher = Launcher(build_parser().parse_args([]))
    launcher.args.episode = "e1"
    launcher.health["perception"] = _health("perception", counters)
    launcher._print_summary(3.0)
    assert expected in capsys.readouterr().out
