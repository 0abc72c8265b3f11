"""The supervisor's policy: bounded restarts with doubling back-off, per service; what the
compose file does not let restart (the simulator) is reported with the reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.launcher.compose import ComposeError, load_compose
from services.launcher.supervise import Restart, RestartPolicy, describe_exit
from services.launcher.up import DEFAULT_COMPOSE


def test_back_off_doubles_and_restarts_are_bounded_per_service() -> None:
    policy = RestartPolicy(max_restarts=3, first_delay_s=0.5, max_delay_s=1.5)
    delays = []
    for k in range(3):
        decision = policy.decide("planner", -9, at_s=float(k))
        assert isinstance(decision, Restart) and decision.cause == "killed by SIGKILL"
        delays.append(decision.delay_s)
    assert delays == [0.5, 1.0, 1.5]
    assert isinstance(policy.decide("mapping", 1, at_s=4.0), Restart)  # its own count
    refused = policy.decide("planner", 1, at_s=5.0)
    assert refused == "planner exited with code 1 (after 3 restarts: --restarts 3)"
    assert policy.summary_lines() == [
        "  restarted   planner x3: killed by SIGKILL at 0.0 s; killed by SIGKILL at 1.0 s; "
        "killed by SIGKILL at 2.0 s",
        "  restarted   mapping x1: exited with code 1 at 4.0 s",
    ]


def test_no_restarts_and_not_restartable_services_are_reported() -> None:
    assert RestartPolicy(max_restarts=0).decide("mission", -11, 1.0) == (
        "mission killed by SIGSEGV (restarts are off: --restarts 0)"
    )
    reason = RestartPolicy().decide("sim_bridge", -9, 1.0, restartable=False)
    assert isinstance(reason, str) and reason.startswith(
        "sim_bridge killed by SIGKILL: not restarted, the simulated world"
    )
    assert describe_exit(-200) == "killed by signal 200"


def test_the_compose_file_lets_every_service_but_the_simulator_restart() -> None:
    env = {"COEXPLORE_HOUSE": "two_room"}
    specs = load_compose(DEFAULT_COMPOSE, env)
    assert not specs["sim_bridge"].restartable
    assert all(s.restartable for name, s in specs.items() if name != "sim_bridge")


def test_an_unknown_restart_policy_is_rejected(tmp_path: Path) -> None:
    compose = tmp_path / "compose.yaml"
    compose.write_text("services:\n  a:\n    command: ['true']\n    restart: sometimes\n")
    with pytest.raises(ComposeError, match="restart 'sometimes'"):
        load_compose(compose, {})
