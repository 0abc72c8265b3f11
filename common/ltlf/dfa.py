"""The mission automaton A_φ = (Q, q0, Σ, δ, Q_F) as plain data (paper §IV-B, eq. 6).

Σ = 2^AP: a symbol is the set of atoms true at one step (``Symbol = frozenset[str]``;
names outside :attr:`Dfa.atoms` are ignored). Transitions are symbolic: each edge out of
a state carries a guard in disjunctive normal form, a tuple of cubes with one entry per
atom (1 true, 0 false, -1 either), the encoding of :class:`common.msgs.DfaEdge`. The
guards out of a state are disjoint and cover Σ, so the automaton is deterministic and
complete (the rejecting sink, when there is one, is a state). A compiled automaton
keeps its transitions as one shared decision diagram (:class:`GuardDiagram`) and writes
an edge's cubes out only when they are read.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import overload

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


@dataclass(frozen=True, eq=False)
class GuardDiagram:
    """The transition functions of all states as one reduced ordered decision diagram
    over the atoms (the form MONA keeps its transitions in): δ(q, ·) is the diagram at
    ``roots[q]``.

    Node k tests atom ``var[k]`` (an index into :attr:`Dfa.atoms`) and goes to ``lo[k]``
    if it is false, ``hi[k]`` if true; a reference ``c < 0`` is the target state
    ``-1 - c``. Children come before their parents (``0 <= c < k``), so every walk ends.
    """

    var: Sequence[int]
    lo: Sequence[int]
    hi: Sequence[int]
    roots: Sequence[int]

    def target(self, q: StateId, symbol_mask: int) -> StateId:
        """δ(q, σ) for the symbol as a bit mask over the atoms: one test per level."""
        u = self.roots[q]
        var, lo, hi = self.var, self.lo, self.hi
        while u >= 0:
            u = hi[u] if symbol_mask >> var[u] & 1 else lo[u]
        return -1 - u

    def paths(self, q: StateId, n_atoms: int) -> dict[StateId, list[Cube]]:
        """Target state -> the disjoint cubes of the paths from ``roots[q]`` to it, false
        branches first (targets in order of their first path)."""
        out: dict[StateId, list[Cube]] = {}
        cube = [-1] * n_atoms
        var, lo, hi = self.var, self.lo, self.hi
        # Items (node, atom, value): set cube[atom] = value, then visit node; node
        # _RESTORE only puts the atom back to "either" on the way up.
        stack: list[tuple[int, int, int]] = [(self.roots[q], -1, 0)]
        while stack:
            u, atom, val = stack.pop()
            if atom >= 0:
                cube[atom] = val
            if u == _RESTORE:
                continue
            if u < 0:
                out.setdefault(-1 - u, []).append(tuple(cube))
                continue
            v = var[u]
            stack.append((_RESTORE, v, -1))
            stack.append((hi[u], v, 1))
            stack.append((lo[u], v, 0))
        return out

    def n_cubes(self) -> int:
        """Cubes [count] that :meth:`paths` writes out over all states (one per path),
        counted without writing them."""
        count: list[int] = []
        for lo, hi in zip(self.lo, self.hi, strict=True):
            count.append((1 if lo < 0 else count[lo]) + (1 if hi < 0 else count[hi]))
        return sum(1 if r < 0 else count[r] for r in self.roots)

    def targets(self, q: StateId) -> list[StateId]:
        """The distinct targets of the transitions out of q, in increasing order."""
        return sorted(self.witnesses(q))

    def witnesses(self, q: StateId) -> dict[StateId, int]:
        """Each target of the transitions out of q with one symbol (a bit mask over the
        atoms) that leads there. Along a path the atoms tested only increase, so the bits
        set above a node never clash with those below it."""
        var, lo, hi = self.var, self.lo, self.hi
        found: dict[StateId, int] = {}
        visited: set[int] = set()
        stack = [(self.roots[q], 0)]
        while stack:
            u, symbol = stack.pop()
            if u < 0:
                found.setdefault(-1 - u, symbol)
            elif u not in visited:
                visited.add(u)
                stack.append((hi[u], symbol | 1 << var[u]))
                stack.append((lo[u], symbol))
        return found

    def lazy_edges(self, q: StateId, targets: Iterable[StateId], n_atoms: int) -> tuple[Edge, ...]:
        """The edges out of q towards ``targets``, their cubes written out when read."""
        state = _StateGuards(self, q, n_atoms)
        return tuple(Edge.from_diagram(t, state) for t in targets)


#: A work item of :meth:`GuardDiagram.paths` that only restores a cube entry.
_RESTORE = -(1 << 62)


class _StateGuards:
    """The guards out of one state, written out as cubes from the diagram on first use."""

    __slots__ = ("_cubes", "diagram", "n_atoms", "q")

    def __init__(self, diagram: GuardDiagram, q: StateId, n_atoms: int) -> None:
        self.diagram = diagram
        self.q = q
        self.n_atoms = n_atoms
        self._cubes: dict[StateId, list[Cube]] | None = None

    def cubes(self, target: StateId) -> tuple[Cube, ...]:
        if self._cubes is None:
            self._cubes = self.diagram.paths(self.q, self.n_atoms)
        return tuple(self._cubes.get(target, ()))


class Edge:
    """A transition to ``target`` taken by the symbols matching any of ``cubes``.

    The cubes are given, or (:meth:`from_diagram`) written out of the automaton's
    :class:`GuardDiagram` when first read: an automaton with millions of guard cubes
    costs nothing until someone reads them. Edges are equal when their targets and
    cubes are.
    """

    __slots__ = ("_cubes", "_masks", "_state", "target")

    def __init__(self, target: StateId, cubes: Iterable[Cube]) -> None:
        self.target = target
        self._cubes: tuple[Cube, ...] | None = tuple(cubes)
        self._masks: tuple[tuple[int, int], ...] | None = None
        self._state: _StateGuards | None = None

    @classmethod
    def from_diagram(cls, target: StateId, state: _StateGuards) -> Edge:
        edge = cls(target, ())
        edge._cubes = None
        edge._state = state
        return edge

    @property
    def cubes(self) -> tuple[Cube, ...]:
        if self._cubes is None:
            assert self._state is not None
            self._cubes = self._state.cubes(self.target)
        return self._cubes

    @property
    def is_written_out(self) -> bool:
        """Whether the cubes are at hand (given, or already produced from the diagram)."""
        return self._cubes is not None

    def matches(self, symbol_mask: int) -> bool:
        """Whether the symbol (as a bit mask over the DFA's atoms) satisfies the guard."""
        state = self._state
        if state is not None and self._cubes is None:
            return state.diagram.target(state.q, symbol_mask) == self.target
        if self._masks is None:
            self._masks = tuple(cube_masks(c) for c in self.cubes)
        return any(symbol_mask & care == value for care, value in self._masks)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Edge):
            return NotImplemented
        return self.target == other.target and self.cubes == other.cubes

    def __hash__(self) -> int:
        return hash((self.target, self.cubes))

    def __repr__(self) -> str:
        cubes = repr(self._cubes) if self._cubes is not None else "<from the diagram>"
        return f"Edge(target={self.target}, cubes={cubes})"


class _DiagramEdges(Sequence[tuple[Edge, ...]]):
    """``Dfa.edges`` of an automaton made from its diagram: the edges out of a state are
    made on first access (their cubes on first read)."""

    __slots__ = ("_diagram", "_n_atoms", "_out")

    def __init__(self, diagram: GuardDiagram, n_atoms: int) -> None:
        self._diagram = diagram
        self._n_atoms = n_atoms
        self._out: list[tuple[Edge, ...] | None] = [None] * len(diagram.roots)

    def __len__(self) -> int:
        return len(self._out)

    @overload
    def __getitem__(self, q: int) -> tuple[Edge, ...]: ...

    @overload
    def __getitem__(self, q: slice) -> tuple[tuple[Edge, ...], ...]: ...

    def __getitem__(self, q: int | slice) -> tuple[Edge, ...] | tuple[tuple[Edge, ...], ...]:
        if isinstance(q, slice):
            return tuple(self[i] for i in range(len(self._out))[q])
        q = range(len(self._out))[q]
        out = self._out[q]
        if out is None:
            d = self._diagram
            out = self._out[q] = d.lazy_edges(q, d.targets(q), self._n_atoms)
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return f"<edges of {len(self._out)} states, made from the diagram when read>"


@dataclass(frozen=True)
class Dfa:
    """A complete deterministic automaton with symbolic guards.

    ``edges[q]`` lists the transitions out of state q, at most one per target state;
    states are ``0 .. n_states - 1``. A compiled automaton also carries its
    transitions as a :class:`GuardDiagram` (``diagram``), which :func:`step` follows
    and from which the edges' cubes are written out on demand; it takes no part in
    equality.
    """

    atoms: tuple[str, ...]
    initial: StateId
    accepting: frozenset[StateId]
    edges: Sequence[tuple[Edge, ...]]
    diagram: GuardDiagram | None = field(default=None, repr=False, compare=False)
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {a: i for i, a in enumerate(self.atoms)})
        n = len(self.edges)
        if not 0 <= self.initial < n:
            raise ValueError(f"initial state {self.initial} out of range")
        if self.diagram is not None and len(self.diagram.roots) != n:
            raise ValueError(f"{len(self.diagram.roots)} diagram roots for {n} states")
        if isinstance(self.edges, _DiagramEdges):
            return  # made from the diagram: in range by construction
        width = len(self.atoms)
        for q, out in enumerate(self.edges):
            for e in out:
                if not 0 <= e.target < n:
                    raise ValueError(f"edge {q} -> {e.target} out of range")
                if e.is_written_out and any(len(c) != width for c in e.cubes):
                    raise ValueError(f"edge {q} -> {e.target}: cube length != number of atoms")

    @classmethod
    def from_diagram(
        cls,
        atoms: tuple[str, ...],
        initial: StateId,
        accepting: frozenset[StateId],
        diagram: GuardDiagram,
    ) -> Dfa:
        """The automaton whose transitions are ``diagram``; its edges are made when read."""
        return cls(atoms, initial, accepting, _DiagramEdges(diagram, len(atoms)), diagram)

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
    if dfa.diagram is not None:
        return dfa.diagram.target(q, mask)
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
