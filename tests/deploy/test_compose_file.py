"""deploy/compose.yaml is a valid Compose file (checked by a spec-compliant parser after
YAML merge keys are resolved, as docker compose resolves them) and describes every
service with a command, its dependencies and a healthcheck."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from compose_spec import ComposeSpecification, PyCompose

from services.launcher.compose import ComposeError, interpolate, load_compose
from services.launcher.service import SERVICE_NAMES

COMPOSE = Path(__file__).resolve().parents[2] / "deploy" / "compose.yaml"


def test_compose_file_is_valid_for_the_compose_spec() -> None:
    document = yaml.safe_load(COMPOSE.read_text())
    compose = PyCompose.from_json(json.dumps(document))
    compose.validate()
    ComposeSpecification.model_validate(document)
    assert set(compose.service_names()) == set(SERVICE_NAMES)


def test_every_service_has_command_environment_and_healthcheck() -> None:
    specs = load_compose(COMPOSE, {})
    for spec in specs.values():
        assert spec.command[:3] == ("python", "-m", f"services.{spec.name}")
        assert spec.healthcheck is not None and spec.name in spec.healthcheck.test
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
