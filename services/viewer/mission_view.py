"""The mission in Foxglove (paper §III, §IV-B): the formula φ, the DFA state q_k of A_φ,
the atoms true now, dwell progress against τ, the verdict; and one ``foxglove.Log`` line
per DFA transition and per verdict, so the Log panel reads as the mission's story."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from foxglove.messages import Log, LogLevel

from common.msgs import DfaMsg, DfaTransition, EpisodeSummary, MissionState
from services.viewer.primitives import timestamp

LOG_NAME = "mission"


def mission_json(state: MissionState, dfa: DfaMsg | None, formula: str) -> dict[str, Any]:
    """The ``/mission/state`` message (schema :data:`services.viewer.topics.MISSION_SCHEMA`)."""
    atoms: dict[str, dict[str, Any]] = {}
    if dfa is not None:
        atoms = {
            name: {"object": spec.object, "dwell_s": float(spec.dwell_s or 0.0)}
            for name, spec in dfa.atom_specs.items()
        }
    return {
        "stamp_s": float(state.header.stamp_s),
        "mission_name": state.mission_name,
        "formula": (dfa.formula if dfa is not None and dfa.formula else formula),
        "atoms": atoms,
        "dfa_state": int(state.dfa_state),
        "n_states": int(dfa.n_states) if dfa is not None else 0,
        "accepting": [int(q) for q in dfa.accepting] if dfa is not None else [],
        "status": state.status,
        "reason": state.reason,
        "true_atoms": list(state.true_atoms),
        "dwell_progress_s": {k: float(v) for k, v in state.dwell_progress_s.items()},
        "credits": [
            {
                "atom": c.atom,
                "object_id": int(c.object_id),
                "belief": float(c.belief),
                "credited": bool(c.credited),
            }
            for c in state.credits
        ],
        "transitions": len(state.history),
    }


def transition_line(t: DfaTransition) -> Log:
    atoms = ", ".join(t.true_atoms) if t.true_atoms else "no atom"
    return Log(
        timestamp=timestamp(t.stamp_s),
        level=LogLevel.Info,
        message=f"q{t.source} -> q{t.target} on {{{atoms}}}",
        name=LOG_NAME,
    )


def verdict_line(state: MissionState) -> Log:
    level = LogLevel.Info if state.status in ("running", "accepted") else LogLevel.Warning
    return Log(
        timestamp=timestamp(state.header.stamp_s),
        level=level,
        message=f"mission {state.mission_name}: {state.status.upper()} in q{state.dfa_state}"
        + (f" ({state.reason})" if state.reason else ""),
        name=LOG_NAME,
    )


def episode_line(summary: EpisodeSummary) -> Log:
    level = LogLevel.Info if summary.outcome == "accepted" else LogLevel.Warning
    text = (
        f"episode ended: {summary.outcome.upper()} after {summary.sim_time_s:.1f} s, "
        f"{summary.distance_m:.2f} m, coverage {100 * summary.coverage:.1f} %"
    )
    if summary.gt_satisfied is not None:
        text += f"; ground truth: {'satisfied' if summary.gt_satisfied else 'not satisfied'}"
    if summary.causes:
        text += f"; causes: {', '.join(summary.causes)}"
    if summary.undetected:
        text += f"; never detected: {', '.join(summary.undetected)}"
    if summary.end_reason:
        text += f" ({summary.end_reason})"
    return Log(
        timestamp=timestamp(summary.header.stamp_s), level=level, message=text, name="episode"
    )


class MissionLog:
    """Turns a stream of mission states into log lines: each transition once (the state's
    history is cumulative), and the status whenever it changes."""

    def __init__(self) -> None:
        self.seen_transitions = 0
        self.status: str | None = None

    def lines(self, state: MissionState) -> Sequence[Log]:
        out: list[Log] = []
        if len(state.history) < self.seen_transitions:
            self.seen_transitions = 0  # a new mission (mission/set): its history restarts
        for t in state.history[self.seen_transitions :]:
            out.append(transition_line(t))
        self.seen_transitions = len(state.history)
        if state.status != self.status:
            out.append(verdict_line(state))
            self.status = state.status
        return out
