"""The mission automaton A_φ = (Q, q0, Σ, δ, Q_F) as plain data (paper §IV-B, eq. 6).

Σ = 2^AP: a symbol is the set of atoms true at one step (``Symbol = frozenset[str]``;
names outside :attr:`Dfa.atoms` are ignored). Transitions are symbolic: each edge out of
a state carries a guard in disjunctive normal form, a tuple of cubes with one entry per
atom (1 true, 0 false, -1 either), the encoding of :class:`common.msgs.DfaEdge`. The
guards out of a state are disjoint and cover Σ, so the automaton is deterministic and
complete (the rejecting sink, when there is one, is a state).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from common.msgs import AtomSpec, DfaEdge, DfaMsg, Header

Symbol = frozenset[str]
StateId = int
#: One entry per atom of the DFA: 1 the atom is true, 0 false, -1 either.
Cube = tuple[int, ...]


def cube_masks(cube: Cube) -> tuple[int, int]:
    """(care, value) bit masks of a cube: a symbol mask ``s`` matches iff ``s & care == value``."""
    care = value = 0
    for i, v in enumerate(cube):
        if v == 1:
            care |= 1 << i
            value |= 1 << i
        elif v == 0:
            care |= 1 << i
        elif v != -1:
            raise ValueError(f"cube entry {v} is not 1, 0 or -1")
    return care, value


@dataclass(frozen=True)
class Edge:
    """A transition to ``target`` taken by the symbols matching any of ``cubes``."""

    target: StateId
    cubes: tuple[Cube, ...]

    @cached_property
    def _masks(self) -> tuple[tuple[int, int], ...]:
        return tuple(cube_masks(c) for c in self.cubes)

    def matches(self, symbol_mask: int) -> bool:
        """Whether the symbol (as a bit mask over the DFA's atoms) satisfies the guard."""
        return any(symbol_mask & care == value for care, value in self._masks)


@dataclass(frozen=True)
class Dfa:
    """A complete deterministic automaton with symbolic guards.

    ``edges[q]`` lists the transitions out of state q, at most one per target state;
    states are ``0 .. n_states - 1``.
    """

    atoms: tuple[str, ...]
    initial: StateId
    accepting: frozenset[StateId]
    edges: tuple[tuple[Edge, ...], ...]
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {a: i for i, a in enumerate(self.atoms)})
        n = len(self.edges)
        if not 0 <= self.initial < n:
            raise ValueError(f"initial state {self.initial} out of range")
        for q, out in enumerate(self.edges):
            for e in out:
                if not 0 <= e.target < n:
                    raise ValueError(f"edge {q} -> {e.target} out of range")
                if set(map(len, e.cubes)) - {len(self.atoms)}:
                    raise ValueError(f"edge {q} -> {e.target}: cube length != number of atoms")

    @property
    def n_states(self) -> int:
        return len(self.edges)

    @property
    def states(self) -> range:
        return range(len(self.edges))

    def symbol_mask(self, symbol: Iterable[str]) -> int:
        """Bit mask of the DFA's atoms that are in ``symbol`` (others are ignored)."""
        mask = 0
        for a in symbol:
            i = self._index.get(a)
            if i is not None:
                mask |= 1 << i
        return mask

    def successors(self, q: StateId) -> tuple[StateId, ...]:
        """Distinct target states of the transitions out of q (q itself included if it loops)."""
        return tuple(e.target for e in self.edges[q])


def step(dfa: Dfa, q: StateId, symbol: Collection[str]) -> StateId:
    """δ(q, σ): the state after reading ``symbol`` in state q."""
    mask = dfa.symbol_mask(symbol)
    for e in dfa.edges[q]:
        if e.matches(mask):
            return e.target
    raise ValueError(f"incomplete DFA: no transition out of {q} for {sorted(symbol)}")


def run(dfa: Dfa, trace: Sequence[Collection[str]]) -> StateId:
    """The state reached from q0 after reading ``trace``."""
    q = dfa.initial
    for symbol in trace:
        q = step(dfa, q, symbol)
    return q


def accepts(dfa: Dfa, trace: Sequence[Collection[str]]) -> bool:
    """Whether the finite trace is in the language (the empty trace: is q0 accepting)."""
    return run(dfa, trace) in dfa.accepting


def dfa_to_msg(
    dfa: Dfa,
    header: Header,
    mission_name: str,
    atom_specs: Mapping[str, AtomSpec] | None = None,
) -> DfaMsg:
    """The wire form of the automaton, ``mission/dfa``; ``atom_specs`` should carry the
    effective dwell of each atom (:func:`common.ltlf.mission_file.effective_atoms`)."""
    edges = tuple(
        DfaEdge(source=q, target=e.target, cubes=e.cubes)
        for q, out in enumerate(dfa.edges)
        for e in out
    )
    return DfaMsg(
        header=header,
        mission_name=mission_name,
        atoms=dfa.atoms,
        atom_specs=dict(atom_specs or {}),
        n_states=dfa.n_states,
        initial=dfa.initial,
        accepting=tuple(sorted(dfa.accepting)),
        edges=edges,
    )


def dfa_from_msg(msg: DfaMsg) -> Dfa:
    """Rebuild the automaton from its wire form (raises ValueError if inconsistent)."""
    out: list[list[Edge]] = [[] for _ in range(msg.n_states)]
    for e in msg.edges:
        if not 0 <= e.source < msg.n_states:
            raise ValueError(f"edge source {e.source} out of range")
        cubes = tuple(tuple(c) for c in e.cubes)
        if any(v not in (-1, 0, 1) for c in cubes for v in c):
            raise ValueError(f"edge {e.source} -> {e.target}: cube entries must be 1, 0 or -1")
        out[e.source].append(Edge(e.target, cubes))
    return Dfa(
        atoms=tuple(msg.atoms),
        initial=msg.initial,
        accepting=frozenset(msg.accepting),
        edges=tuple(tuple(o) for o in out),
    )


def guard_text(cubes: Sequence[Cube], atoms: Sequence[str]) -> str:
    """A readable guard: ``a & !b | c``; ``true`` for the full cube."""
    terms = []
    for cube in cubes:
        lits = [a if v == 1 else f"!{a}" for a, v in zip(atoms, cube, strict=True) if v != -1]
        terms.append(" & ".join(lits) if lits else "true")
    return " | ".join(terms) if terms else "false"
