"""The launcher's supervision policy: which service that dies is started again, when,
and how often (ARCHITECTURE.md §8 `coexplore up`; README "What coexplore up does").

A service whose compose ``restart`` policy allows it (``deploy/compose.yaml``) and that
exits while the episode runs (a crash, an OOM kill, ``kill -9``) is started again after a
back-off that doubles with each restart of that service, up to
``max_restarts`` times per service; beyond that the run breaks as it would without
supervision. A restarted lockstep participant joins the running episode at the tick the
simulator is stalled on (``common.bus.runtime``) and resumes its own state from the
state directory: mapping its grid and scan journal, mission its DFA state and dwell
progress, planner its strategy's memory, perception its scene graph. The simulator
(``sim_bridge``, ``restart: "no"``) is not restarted: the world it simulates (the robot's
pose, the ground truth of the episode) is not persisted, so the episode cannot go on
without it; the summary says so.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass, field

#: Why a service is not restarted (its compose file says ``restart: "no"``).
WHY_NOT_RESTARTED = {
    "sim_bridge": "the simulated world (the robot's pose, the episode's ground truth) is "
    "not persisted, so the episode cannot go on without it",
}


def describe_exit(code: int) -> str:
    """``exited with code 2`` / ``killed by SIGKILL`` (asyncio gives -N for signal N)."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


@dataclass(frozen=True)
class Restart:
    """One restart: which service, why it died, when [s since the launcher started]."""

    service: str
    cause: str
    at_s: float
    delay_s: float


@dataclass
class RestartPolicy:
    """Bounded restarts with exponential back-off [s]: ``first_delay_s * 2**k``, at most
    ``max_delay_s``, for the k-th restart (k = 0, 1, ...) of a service."""

    max_restarts: int = 3
    first_delay_s: float = 0.5
    max_delay_s: float = 8.0
    done: list[Restart] = field(default_factory=list)

    def count(self, service: str) -> int:
        return sum(1 for r in self.done if r.service == service)

    def decide(
        self, service: str, code: int, at_s: float, *, restartable: bool = True
    ) -> Restart | str:
        """A :class:`Restart` to carry out, or why the service is not started again
        (``restartable``: its compose restart policy allows it)."""
        cause = describe_exit(code)
        if not restartable:
            why = WHY_NOT_RESTARTED.get(service, 'its compose restart policy is "no"')
            return f"{service} {cause}: not restarted, {why}"
        k = self.count(service)
        if k >= self.max_restarts:
            limit = f"after {k} restart{'s' if k != 1 else ''}" if k else "restarts are off"
            return f"{service} {cause} ({limit}: --restarts {self.max_restarts})"
        restart = Restart(service, cause, at_s, min(self.first_delay_s * 2**k, self.max_delay_s))
        self.done.append(restart)
        return restart

    def summary_lines(self) -> list[str]:
        """One line per restarted service, for the launcher's summary."""
        lines = []
        for service in dict.fromkeys(r.service for r in self.done):
            events = [r for r in self.done if r.service == service]
            what = "; ".join(f"{r.cause} at {r.at_s:.1f} s" for r in events)
            lines.append(f"  restarted   {service} x{len(events)}: {what}")
        return lines
