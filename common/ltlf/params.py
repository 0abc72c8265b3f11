"""Parameters of mission monitoring (paper §V "Mission monitoring") and the bounds of
the LTLf compiler (paper §IV-B)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class CompileLimits(BaseModel):
    """What one LTLf -> DFA compilation may use before it is refused
    (:class:`common.ltlf.compiler.FormulaTooLarge`). The checks run inside the compiler,
    often enough that a refusal comes within a few milliseconds of the bound."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Wall-clock time [s] of one compilation.
    max_seconds: float = Field(default=30.0, gt=0.0)
    #: States [count] explored (before minimisation).
    max_states: int = Field(default=200_000, ge=1)
    #: Growth of the process's resident memory [MiB] during one compilation.
    max_memory_mb: float = Field(default=4096.0, gt=0.0)
    #: Guard cubes [count] of the automaton once written out (what a ``DfaMsg``
    #: carries). The compiler keeps guards as a diagram and counts its cubes without
    #: writing them, so a consumer that writes them out stays bounded too.
    max_cubes: int = Field(default=10**12, ge=1)


class MissionParams(BaseModel):
    """A proposition holds within r_visit of an instance after tau_visit (0 under negation)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Distance [m] from an object instance within which the robot is "at" it.
    r_visit_m: float = Field(default=0.75, gt=0.0)
    #: Default dwell τ [s] of an atom that occurs positively and gives no ``dwell_s``.
    tau_visit_s: float = Field(default=5.0, ge=0.0)
    #: The monitor credits a dwell τ > 0 only after τ + this [s] in range of the estimate:
    #: an estimated footprint is crossed up to ~1 m before the true one (a footprint
    #: grown by one column's depth taken from something in front: at the ~0.5 m/s of an
    #: approach, 1-2 s early), and the stay must last τ at the true object too (τ = 0
    #: stays immediate).
    dwell_margin_s: float = Field(default=2.0, ge=0.0)
    #: Directory [path] where the mission service persists its state after each change and
    #: resumes from on start; ``None``: no persistence. One file per robot id.
    state_dir: str | None = None
    #: Consecutive plans [count] with nothing left to do (no frontier, no reachable
    #: target) after which a running mission is declared infeasible: the objects it still
    #: needs are mapped but cannot be reached (often a misdetection). At 2 Hz, 10 is 5 s.
    stuck_plans: int = Field(default=10, ge=1)
    #: Bounds of compiling a mission formula: a mission beyond them is rejected, so the
    #: mission service never blocks its event loop for long or runs out of memory.
    compile_limits: CompileLimits = CompileLimits(
        max_seconds=2.0, max_states=20_000, max_memory_mb=512.0, max_cubes=200_000
    )
