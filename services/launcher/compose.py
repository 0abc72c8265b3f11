"""Reading ``deploy/compose.yaml`` the way ``docker compose`` does, for ``coexplore up``.

Only what the launcher needs: YAML merge keys (resolved by the YAML loader), variable
interpolation (``${VAR}``, ``${VAR:-default}``, ``${VAR-default}``, ``$$``), and per
service the command, environment, ``depends_on`` conditions, healthcheck, restart policy
(whether the launcher's supervisor may start it again) and profiles (a
service with profiles is optional: it runs only when one of them is active, or when it is
asked for by name, as ``docker compose --profile P`` does).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

_VARIABLE = re.compile(r"\$(?:(\$)|\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?-)([^}]*))?\})")


class ComposeError(ValueError):
    """A compose file the launcher cannot run."""


def interpolate(text: str, env: Mapping[str, str]) -> str:
    """Substitute compose variables in ``text`` from ``env``."""

    def substitute(match: re.Match[str]) -> str:
        if match.group(1):
            return "$"
        name, operator, default = match.group(2), match.group(3), match.group(4)
        value = env.get(name)
        if operator == ":-" and not value:
            return default or ""
        if operator == "-" and value is None:
            return default or ""
        return value or ""

    return _VARIABLE.sub(substitute, text)


def _interpolate_tree(node: Any, env: Mapping[str, str]) -> Any:
    if isinstance(node, str):
        return interpolate(node, env)
    if isinstance(node, list):
        return [_interpolate_tree(item, env) for item in node]
    if isinstance(node, dict):
        return {key: _interpolate_tree(value, env) for key, value in node.items()}
    return node


@dataclass(frozen=True)
class Healthcheck:
    test: tuple[str, ...]
    interval_s: float = 2.0
    retries: int = 30


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    command: tuple[str, ...]
    environment: dict[str, str] = field(default_factory=dict)
    depends_on: dict[str, str] = field(default_factory=dict)
    healthcheck: Healthcheck | None = None
    profiles: tuple[str, ...] = ()
    #: compose ``restart``: "no" (the default), "on-failure", "always", "unless-stopped".
    restart: str = "no"

    @property
    def restartable(self) -> bool:
        return self.restart != "no"

    def enabled(self, active_profiles: frozenset[str]) -> bool:
        """Whether the service runs with these profiles active (always, without profiles)."""
        return not self.profiles or bool(active_profiles & set(self.profiles))


def _restart(name: str, raw: Any) -> str:
    value = "no" if raw is False else str(raw)
    if value.split(":")[0] not in ("no", "on-failure", "always", "unless-stopped"):
        raise ComposeError(f"service {name}: restart {raw!r} is not a compose restart policy")
    return value


def _profiles(name: str, raw: Any) -> tuple[str, ...]:
    if raw is None:
        return ()
    if isinstance(raw, list) and all(isinstance(p, str) for p in raw):
        return tuple(raw)
    raise ComposeError(f"service {name}: profiles must be a list of strings")


def _duration_s(value: Any) -> float:
    if isinstance(value, int | float):
        return float(value)
    match = re.fullmatch(r"\s*([0-9.]+)\s*(ms|s|m|h)?\s*", str(value))
    if not match:
        raise ComposeError(f"bad duration {value!r}")
    scale = {"ms": 0.001, "s": 1.0, "m": 60.0, "h": 3600.0}[match.group(2) or "s"]
    return float(match.group(1)) * scale


def _command(name: str, raw: Any) -> tuple[str, ...]:
    if isinstance(raw, str):
        return tuple(raw.split())
    if isinstance(raw, list) and all(isinstance(x, str) for x in raw):
        return tuple(raw)
    raise ComposeError(f"service {name}: command must be a string or a list of strings")


def _environment(name: str, raw: Any) -> dict[str, str]:
    if raw is None:
        return {}
    if isinstance(raw, dict):
        return {str(k): "" if v is None else str(v) for k, v in raw.items()}
    if isinstance(raw, list):
        env = {}
        for item in raw:
            key, _, value = str(item).partition("=")
            env[key] = value
        return env
    raise ComposeError(f"service {name}: environment must be a mapping or a list")


def _depends_on(name: str, raw: Any) -> dict[str, str]:
    if raw is None:
        return {}
    if isinstance(raw, list):
        return {str(dep): "service_started" for dep in raw}
    if isinstance(raw, dict):
        return {
            str(dep): str((cfg or {}).get("condition", "service_started"))
            for dep, cfg in raw.items()
        }
    raise ComposeError(f"service {name}: depends_on must be a list or a mapping")


def load_compose(path: Path, env: Mapping[str, str]) -> dict[str, ServiceSpec]:
    """The services of a compose file, interpolated with ``env``, in dependency order."""
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ComposeError(f"{path}: {exc}") from exc
    if not isinstance(document, dict) or not isinstance(document.get("services"), dict):
        raise ComposeError(f"{path}: no services")
    document = _interpolate_tree(document, env)
    specs: dict[str, ServiceSpec] = {}
    for name, raw in document["services"].items():
        if not isinstance(raw, dict) or "command" not in raw:
            raise ComposeError(f"service {name}: needs a command")
        health = None
        if isinstance(raw.get("healthcheck"), dict):
            hc = raw["healthcheck"]
            test = hc.get("test", [])
            test = test.split() if isinstance(test, str) else list(test)
            if test and test[0] in ("CMD", "CMD-SHELL"):
                test = test[1:]
            health = Healthcheck(
                test=tuple(str(t) for t in test),
                interval_s=_duration_s(hc.get("interval", "2s")),
                retries=int(hc.get("retries", 30)),
            )
        specs[name] = ServiceSpec(
            name=name,
            command=_command(name, raw["command"]),
            environment=_environment(name, raw.get("environment")),
            depends_on=_depends_on(name, raw.get("depends_on")),
            healthcheck=health,
            profiles=_profiles(name, raw.get("profiles")),
            restart=_restart(name, raw.get("restart", "no")),
        )
    for spec in specs.values():
        for dep in spec.depends_on:
            if dep not in specs:
                raise ComposeError(f"service {spec.name} depends on unknown service {dep}")
    return {name: specs[name] for name in start_order(specs)}


def start_order(specs: Mapping[str, ServiceSpec]) -> list[str]:
    """Services sorted so that each comes after its dependencies (file order otherwise)."""
    order: list[str] = []
    visiting: set[str] = set()

    def visit(name: str) -> None:
        if name in order:
            return
        if name in visiting:
            raise ComposeError(f"dependency cycle through {name}")
        visiting.add(name)
        for dep in specs[name].depends_on:
            visit(dep)
        visiting.discard(name)
        order.append(name)

    for name in specs:
        visit(name)
    return order
