"""deploy/compose.yaml is a valid Compose file (checked by a spec-compliant parser after
YAML merge keys and variables are resolved, as docker compose resolves them) and
describes every service with a command, its dependencies and a healthcheck that starts
no Python; one image, volumes for missions, houses and state, loopback-only published
ports, and the outcome as sim_bridge's exit code."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from compose_spec import ComposeSpecification, PyCompose

from services.launcher.compose import ComposeError, interpolate, load_compose
from services.launcher.service import SERVICE_NAMES

COMPOSE = Path(__file__).resolve().parents[2] / "deploy" / "compose.yaml"


def test_compose_file_is_valid_for_the_compose_spec() -> None:
    # Variables are substituted first, as docker compose does (with their defaults here).
    document = yaml.safe_load(interpolate(COMPOSE.read_text(), {}))
    compose = PyCompose.from_json(json.dumps(document))
    compose.validate()
    ComposeSpecification.model_validate(document)
    assert set(compose.service_names()) == set(SERVICE_NAMES)


def test_every_service_has_command_environment_and_healthcheck() -> None:
    specs = load_compose(COMPOSE, {})
    for spec in specs.values():
        assert spec.command[:3] == ("python", "-m", f"services.{spec.name}")
        assert spec.healthcheck is not None
        assert spec.environment["COEXPLORE_BUS__CONNECT"] == '["tcp/router:7447"]'
    assert next(iter(specs)) == "router"
    assert specs["perception"].depends_on == {
        "router": "service_healthy",
        "vlm_stub": "service_healthy",
    }


def test_interpolation_follows_compose_rules() -> None:
    env = {"SET": "x", "EMPTY": ""}
    assert interpolate("${SET:-d}/${EMPTY:-d}/${UNSET:-d}", env) == "x/d/d"
    assert interpolate("${EMPTY-d}/${UNSET-d}/$${SET}", env) == "/d/${SET}"
    assert interpolate("${SET}${UNSET}", env) == "x"


def test_dependency_cycles_and_unknown_services_are_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "compose.yaml"
    bad.write_text(
        "services:\n  a: {command: x, depends_on: [b]}\n  b: {command: y, depends_on: [a]}\n"
    )
    with pytest.raises(ComposeError, match="cycle"):
        load_compose(bad, {})
    bad.write_text("services:\n  a: {command: x, depends_on: [zz]}\n")
    with pytest.raises(ComposeError, match="unknown service zz"):
        load_compose(bad, {})


def _services() -> dict[str, Any]:
    document = yaml.safe_load(COMPOSE.read_text())
    services: dict[str, Any] = document["services"]
    return services


def test_one_image_and_healthchecks_that_start_no_python() -> None:
    services = _services()
    assert {s["image"] for s in services.values()} == {"coexplore:latest"}
    for name, service in services.items():
        test = service["healthcheck"]["test"]
        assert "python" not in " ".join(test), (name, test)
        assert test[1] in ("test", "bash"), (name, test)
        # Checked every 30 s once up; quickly only while starting.
        assert service["healthcheck"]["interval"] == "30s"
        assert service["healthcheck"]["start_interval"] == "1s"
    assert (
        yaml.safe_load(COMPOSE.read_text())["x-service"]["environment"]["COEXPLORE_HEALTH_FILE"]
        == services["mapping"]["healthcheck"]["test"][-1]
    )


def test_published_ports_are_loopback_only_by_default() -> None:
    published = {name: service.get("ports", []) for name, service in _services().items()}
    assert published["router"] and published["viewer"]
    for name, ports in published.items():
        for port in ports:
            assert interpolate(port, {}).startswith("127.0.0.1:"), (name, port)
    assert interpolate(published["router"][0], {"COEXPLORE_PUBLISH_HOST": "0.0.0.0"}) == (
        "0.0.0.0:7447:7447"
    )


def test_missions_houses_and_state_are_volumes() -> None:
    for name, service in _services().items():
        mounts = [interpolate(v, {}) for v in service["volumes"]]
        assert "../missions:/app/missions:ro" in mounts, name
        assert "./houses:/app/houses:ro" in mounts, name
        assert "state:/state" in mounts, name
        env = service["environment"]
        assert interpolate(env["COEXPLORE_GRID__STATE_DIR"], {}) == "/state"
    assert "state" in yaml.safe_load(COMPOSE.read_text())["volumes"]
    assert (COMPOSE.parent / "houses").is_dir()


def test_the_outcome_is_the_exit_code_of_sim_bridge() -> None:
    """`up --exit-code-from sim_bridge` needs sim_bridge to exit with the outcome."""
    from common.msgs import OUTCOME_EXIT_CODES
    from common.settings import Settings
    from common.world.fixtures import two_room_house
    from services.sim_bridge.node import SimBridgeService

    sim = SimBridgeService(Settings(), two_room_house())
    assert sim.exit_code() == 3  # no outcome: the run broke
    for outcome, code in OUTCOME_EXIT_CODES.items():
        sim.outcome = outcome  # type: ignore[assignment]
        assert sim.exit_code() == code
    assert OUTCOME_EXIT_CODES["accepted"] == 0 and OUTCOME_EXIT_CODES["infeasible"] == 1


def test_dockerignore_keeps_the_build_context_small() -> None:
    ignored = (COMPOSE.parents[1] / ".dockerignore").read_text().split()
    for entry in (".git", ".venv", "tests", "**/__pycache__"):
        assert entry in ignored


@pytest.mark.parametrize("name", sorted(p.name for p in (COMPOSE.parent / "zenoh").glob("*.json5")))
def test_every_zenoh_config_is_one_zenoh_accepts(name: str) -> None:
    """zenoh rejects unknown keys: each file loads, and gives the mode its name says."""
    from common.bus.zenoh_bus import make_config
    from common.settings import BusParams

    path = COMPOSE.parent / "zenoh" / name
    conf = make_config(BusParams(config_file=str(path)))
    expected = "router" if name.startswith(("robot.", "robot_secure", "local")) else "client"
    assert json.loads(conf.get_json("mode")) == expected
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    if "secure" in name:
        assert json.loads(conf.get_json("transport/link/tls/root_ca_certificate"))
        assert json.loads(conf.get_json("transport/auth/usrpwd/user"))
