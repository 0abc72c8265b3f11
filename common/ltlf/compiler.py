"""LTLf -> minimal DFA (paper §IV-B: the automaton A_φ of eq. 6).

The construction is formula progression (Bacchus & Kabanza 1998; the LTLf automaton of
De Giacomo & Vardi 2013) carried out symbolically on BDDs:

1. The formula is put in negation normal form (:func:`common.ltlf.semantics.nnf`).
2. Each subformula ψ *unfolds* into a Boolean function of the current step's atoms and
   of *obligation* variables ``N(ψ')`` (ψ' must hold from the next step, which must
   exist) and ``WN(ψ')`` (likewise, unless the trace ends here)::

       unfold(X ψ)   = N(ψ)                  unfold(WX ψ) = WN(ψ)
       unfold(F ψ)   = unfold ψ ∨ N(F ψ)     unfold(G ψ)  = unfold ψ ∧ WN(G ψ)
       unfold(φ U ψ) = unfold ψ ∨ (unfold φ ∧ N(φ U ψ))
       unfold(φ R ψ) = unfold ψ ∧ (unfold φ ∨ WN(φ R ψ))
       unfold(φ W ψ) = unfold ψ ∨ (unfold φ ∧ WN(φ W ψ))

3. Atoms come first in the variable order, so in the BDD of an unfolding every path
   over the atoms ends in a function of obligations only: that function is the
   successor state, and the paths leading to it are its guard. States are these
   canonical BDD nodes ("what remains to be satisfied"), so equal residual obligations
   are one state without any formula rewriting. The successor's unfolding substitutes
   ``unfold(ψ')`` for each obligation (memoised on BDD nodes).
4. A state is accepting when its obligations hold at the end of the trace (``N`` false,
   ``WN`` true); the initial state is accepting when φ holds on the empty trace
   (convention of :mod:`common.ltlf.semantics`, the one LTLf2DFA/MONA use).
5. Language-equivalent residuals are merged while exploring, not only at the end: a
   sound, syntactic entailment between obligations (``N(ψ) → N(φ)`` when ψ ⊨ φ, e.g.
   ``p2 U p3`` ⊨ ``p1 U (p2 U p3)``) gives a constraint C that every reachable
   assignment of the obligations satisfies, so a residual ``u`` and ``u ∧ C`` accept
   the same traces; ``u ∧ C`` is the canonical key of a state. ``p1 U (p2 U … pn)``
   then explores n + 1 states instead of 2^n.
6. Moore partition refinement minimises the automaton; the signature of a state is its
   transition function with successors replaced by their classes, kept as a reduced
   multi-terminal decision diagram over the atoms, so equal signatures are equal keys
   (for large automata each round relabels the diagram one atom level at a time on
   arrays). The minimal automaton's states are the classes, numbered by their first
   explored state. A partition into singletons is stable as it is, and when no two
   leaves of the atom layer are one state the layer is already that partition's
   reduced diagram (distinct BDD nodes stay distinct): no further pass is made.
   Residuals with the same transition function and acceptance are one state without
   refinement, and the initial state's unfolding is composed from its temporal
   conjuncts' obligations like any residual's (:meth:`_Progression.initial`).

Transitions are never enumerated over 2^|AP|: the automaton keeps the reduced diagram
of its classes' signatures as its transitions (:class:`common.ltlf.dfa.GuardDiagram`),
and the guards come out of it as disjoint cubes when they are read.

Before unfolding, the NNF is simplified by its values at the last step
(:mod:`common.ltlf.end_values`: ``G F X p`` is false, ``F WX p`` true), so that states
only minimisation could tell from the sink are not explored.

Nothing recurses on the depth of the formula (the BDD operations recurse on variable
levels only), and every compilation runs within :class:`common.ltlf.params.CompileLimits`
(time, explored states, memory growth): past a bound it stops with
:class:`FormulaTooLarge`.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from collections.abc import Callable, Container, Sequence
from typing import NamedTuple

import numpy as np

from common.ltlf.bdd import FALSE, TRUE, Bdd
from common.ltlf.dfa import Cube, Dfa, Edge, GuardDiagram
from common.ltlf.end_values import prune_by_end_values
from common.ltlf.params import CompileLimits
from common.ltlf.parser import parse
from common.ltlf.semantics import holds_on_empty, nnf, postorder
from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Eventually,
    FalseF,
    Formula,
    Next,
    Not,
    Or,
    Release,
    TrueF,
    Until,
    WeakNext,
    WeakUntil,
    atoms_of,
)

#: BDD nodes [count] beyond which no more entailment clauses are added to C.
CONSTRAINT_MAX_NODES = 200_000
#: Automata with at most this many states and guard cubes [count] get their guards
#: written out and merged at once (:func:`merge_cubes`): mission automata, read by
#: people; larger ones keep the diagram's path cubes, written out when read.
MERGE_MAX_STATES = 64
MERGE_MAX_CUBES = 512


class FormulaTooLarge(ValueError):
    """A compilation refused at a bound of :class:`CompileLimits` (the message says which)."""


_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
_STATM: list[int] = []  # an open descriptor of /proc/self/statm, once opened


def _rss_bytes() -> int:
    """Resident memory of this process [bytes] (peak RSS where /proc is missing)."""
    try:
        if not _STATM:
            _STATM.append(os.open("/proc/self/statm", os.O_RDONLY))
        return int(os.pread(_STATM[0], 128, 0).split()[1]) * _PAGE
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class _Budget:
    """Time, state and memory bounds of one compilation."""

    def __init__(self, limits: CompileLimits) -> None:
        self.limits = limits
        self.t0 = time.monotonic()
        self.deadline = self.t0 + limits.max_seconds
        self.rss0 = _rss_bytes()
        self.max_growth = limits.max_memory_mb * 2**20
        self.states = 0
        self.ticks = 0

    def refuse(self, why: str) -> FormulaTooLarge:
        elapsed = time.monotonic() - self.t0
        return FormulaTooLarge(
            f"formula too large: {self.states} states after {elapsed:.2f} s ({why})"
        )

    def check(self, _: int = 0) -> None:
        """Time and memory bounds (called every few states and BDD nodes)."""
        if time.monotonic() > self.deadline:
            raise self.refuse(f"time limit {self.limits.max_seconds:g} s")
        growth = _rss_bytes() - self.rss0
        if growth > self.max_growth:
            raise self.refuse(
                f"memory grew {growth / 2**20:.0f} MiB, limit {self.limits.max_memory_mb:g} MiB"
            )

    def tick(self, every: int = 256) -> None:
        """One unit of work that may create no node: check the bounds now and then."""
        self.ticks += 1
        if self.ticks % every == 0:
            self.check()

    def add_state(self) -> None:
        self.states += 1
        if self.states > self.limits.max_states:
            raise self.refuse(f"state limit {self.limits.max_states}")
        if self.states % 64 == 0:
            self.check()


#: Obligation kinds: (strong?, formula). Strong: N(ψ), weak: WN(ψ).
_Obligation = tuple[bool, Formula]


def _sufficient(f: Formula, stop: Container[Formula]) -> set[Formula]:
    """Formulas in ``stop`` that syntactically entail ``f`` by one of the rules
    ψ ⊨ φ | ψ, ψ ⊨ F ψ, ψ ⊨ φ U ψ, ψ ⊨ φ W ψ, applied until a formula of ``stop`` is
    reached (the entailments through it follow from its own): a sound
    under-approximation of ⊨ with O(|f|) members."""
    out: set[Formula] = set()
    seen: set[int] = set()
    stack = list(_weaker_parts(f))
    while stack:
        g = stack.pop()
        if id(g) in seen:
            continue
        seen.add(id(g))
        if g in stop:
            out.add(g)
        else:
            stack.extend(_weaker_parts(g))
    return out


def _weaker_parts(g: Formula) -> tuple[Formula, ...]:
    if isinstance(g, Or):
        return g.operands
    if isinstance(g, Eventually):
        return (g.operand,)
    if isinstance(g, Until | WeakUntil):
        return (g.right,)
    return ()


class _Progression:
    """The symbolic unfoldings of one formula over one atom order."""

    def __init__(self, atoms: Sequence[str], budget: _Budget) -> None:
        self.budget = budget
        self.bdd = Bdd(on_grow=budget.check)
        self.n_atoms = len(atoms)
        self.atom_var = {a: i for i, a in enumerate(atoms)}
        self._obligation_var: dict[_Obligation, int] = {}
        self._obligations: list[_Obligation] = []
        # Unfoldings by node identity (equal subtrees get equal BDDs anyway); the nodes
        # are kept alive so that identities are not reused.
        self._unfold: dict[int, int] = {}
        self._keep: list[Formula] = []
        self._compose: dict[int, int] = {}
        self._obligation_unfold: dict[int, int] = {}  # obligation variable -> its unfolding
        self.constraint = TRUE
        self._canon: dict[int, int] = {}
        self._cut_seen: set[int] = set()
        self._layer: list[int] = []

    def obligation(self, strong: bool, f: Formula) -> int:
        key = (strong, f)
        v = self._obligation_var.get(key)
        if v is None:
            v = self.n_atoms + len(self._obligations)
            self._obligations.append(key)
            self._obligation_var[key] = v
        return self.bdd.variable(v)

    def unfold(self, f: Formula) -> int:
        r = self._unfold.get(id(f))
        if r is None:
            r = postorder(f, self._unfold_needs, self._unfold_build)
        return r

    def _unfold_needs(self, f: Formula) -> Sequence[Formula]:
        if isinstance(f, Next | WeakNext):
            return ()
        return [g for g in f.children() if id(g) not in self._unfold]

    def _unfold_build(self, f: Formula, _: Callable[[Formula], int]) -> int:
        key = id(f)
        r = self._unfold.get(key)
        if r is None:
            r = self.canonical(self._unfold_node(f, self._unfolded))
            self._unfold[key] = r
            self._keep.append(f)
        return r

    def _unfolded(self, f: Formula) -> int:
        return self._unfold[id(f)]

    def _unfold_node(self, f: Formula, value: Callable[[Formula], int]) -> int:
        b = self.bdd
        if isinstance(f, TrueF):
            return TRUE
        if isinstance(f, FalseF):
            return FALSE
        if isinstance(f, Atom):
            return b.variable(self.atom_var[f.name])
        if isinstance(f, Not):  # NNF: the operand is an atom
            return b.neg(value(f.operand))
        if isinstance(f, And):
            return _balanced(b.and_, [value(g) for g in f.operands])
        if isinstance(f, Or):
            return _balanced(b.or_, [value(g) for g in f.operands])
        if isinstance(f, Next):
            return self.obligation(True, f.operand)
        if isinstance(f, WeakNext):
            return self.obligation(False, f.operand)
        if isinstance(f, Eventually):
            return b.or_(value(f.operand), self.obligation(True, f))
        if isinstance(f, Always):
            return b.and_(value(f.operand), self.obligation(False, f))
        if isinstance(f, Until):
            later = b.and_(value(f.left), self.obligation(True, f))
            return b.or_(value(f.right), later)
        if isinstance(f, Release):
            later = b.or_(value(f.left), self.obligation(False, f))
            return b.and_(value(f.right), later)
        if isinstance(f, WeakUntil):
            later = b.and_(value(f.left), self.obligation(False, f))
            return b.or_(value(f.right), later)
        raise TypeError(f"not in negation normal form: {type(f).__name__}")

    def declare_obligations(self, g: Formula) -> None:
        """Create every obligation ``g`` can raise (before any unfolding)."""
        seen: set[int] = set()
        stack = [g]
        while stack:
            f = stack.pop()
            if id(f) in seen:
                continue
            seen.add(id(f))
            if isinstance(f, Next | WeakNext):
                self.obligation(isinstance(f, Next), f.operand)
            elif isinstance(f, Eventually | Until):
                self.obligation(True, f)
            elif isinstance(f, Always | Release | WeakUntil):
                self.obligation(False, f)
            stack.extend(f.children())

    def build_constraint(self) -> None:
        """C: the entailment clauses between the declared obligations."""
        by_formula: dict[Formula, list[int]] = {}
        for (_, f), v in self._obligation_var.items():
            by_formula.setdefault(f, []).append(v)
        b = self.bdd
        clauses: list[tuple[int, int]] = []
        for (strong_b, fb), vb in self._obligation_var.items():
            for fa in _sufficient(fb, by_formula):
                for va in by_formula[fa]:
                    strong_a = self._obligations[va - self.n_atoms][0]
                    # N(a) -> N(b), N(a) -> WN(b), WN(a) -> WN(b); not WN(a) -> N(b).
                    if va != vb and (strong_a or not strong_b):
                        clauses.append((va, vb))
        c = TRUE
        for va, vb in sorted(clauses, key=lambda ab: (-max(ab), -min(ab))):
            c2 = b.and_(c, b.or_(b.neg(b.variable(va)), b.variable(vb)))
            if len(b) > CONSTRAINT_MAX_NODES:
                break  # a weaker C is still sound; it only merges fewer states
            c = c2
        self.constraint = c

    def canonical(self, u: int) -> int:
        """``u ∧ C``: the same language as ``u``, and canonical (the key of a state).

        Unfoldings are kept in this form as they are built, so the atom layer of a state
        never holds more distinct residuals than there are distinct languages C tells
        apart (for ``p1 U (p2 U … pn)``: n, instead of 2^n)."""
        if self.constraint == TRUE:
            return u
        r = self._canon.get(u)
        if r is None:
            self.budget.tick()
            r = self.bdd.and_(u, self.constraint)
            self._canon[u] = r
        return r

    def initial(self, g: Formula) -> int:
        """``unfold(g)``, the initial state's transition function.

        When ``g`` is a temporal formula with an obligation of its own (F, U: ``N(g)``;
        G, R, W: ``WN(g)``), or an And/Or of such, and C is TRUE, ``unfold(g)`` is also
        :meth:`compose` of the obligations' conjunction (disjunction) K: composing K
        substitutes each obligation's unfolding, and ``unfold`` of an And (Or) is the
        conjunction (disjunction) of its operands' unfoldings. It is recorded as such,
        so a residual that asks for exactly those obligations (``G p & F q`` before
        ``q`` is seen) is not composed a second time."""
        if self.constraint == TRUE:
            parts = g.operands if isinstance(g, And | Or) else (g,)
            keys = [self._own_obligation(h) for h in parts]
            if all(k is not None for k in keys):
                op = self.bdd.and_ if isinstance(g, And) else self.bdd.or_
                return self.compose(_balanced(op, [k for k in keys if k is not None]))
        return self.unfold(g)

    def _own_obligation(self, f: Formula) -> int | None:
        """The obligation whose unfolding is ``unfold(f)``, if ``f`` has one."""
        if isinstance(f, Eventually | Until):
            return self.obligation(True, f)
        if isinstance(f, Always | Release | WeakUntil):
            return self.obligation(False, f)
        return None

    def successor(self, u: int) -> int:
        """The unfolding of the state whose key is ``u``: composed from ``u`` restricted
        to C (equal to ``u`` wherever C holds, and free of C's own clauses)."""
        if self.constraint == TRUE:
            return self.compose(u)
        return self.compose(self.bdd.restrict(u, self.constraint))

    def compose(self, root: int) -> int:
        """Unfolding of a residual: each obligation replaced by its operand's unfolding."""
        b, memo = self.bdd, self._compose
        if root <= TRUE:
            return root
        r = memo.get(root)
        if r is not None:
            return r
        var, lo, hi = b.var, b.lo, b.hi
        stack = [root]
        while stack:
            u = stack[-1]
            if u in memo:
                stack.pop()
                continue
            t, e = hi[u], lo[u]
            pending = False
            if t > TRUE and t not in memo:
                stack.append(t)
                pending = True
            if e > TRUE and e not in memo:
                stack.append(e)
                pending = True
            if pending:
                continue
            stack.pop()
            self.budget.tick()
            v = var[u]
            unfolded = self._obligation_unfold.get(v)
            if unfolded is None:
                _, f = self._obligations[v - self.n_atoms]
                unfolded = self._obligation_unfold[v] = self.unfold(f)
            r = b.ite(unfolded, t if t <= TRUE else memo[t], e if e <= TRUE else memo[e])
            memo[u] = r if self.constraint == TRUE else self.canonical(r)
        return memo[root]

    def final(self, u: int) -> bool:
        """Whether a residual holds at the end of the trace (N false, WN true)."""
        b = self.bdd
        while u > TRUE:
            strong, _ = self._obligations[b.var[u] - self.n_atoms]
            u = b.lo[u] if strong else b.hi[u]
        return u == TRUE

    def layer_nodes(self) -> list[int]:
        """The atom-layer nodes :meth:`cut` has walked (the states' transition diagrams
        above their residuals), in walk order."""
        return self._layer

    def cut(self, root: int) -> list[int]:
        """The residuals below the atom layer of ``root`` not found by an earlier call, in
        depth-first (false-first) order: each atom-layer node is walked once in all."""
        n, seen, layer = self.n_atoms, self._cut_seen, self._layer
        var, lo, hi = self.bdd.var, self.bdd.lo, self.bdd.hi
        found: list[int] = []
        stack = [root]
        walked = 0
        while stack:
            u = stack.pop()
            # Down the false branches at once; the true ones wait on the stack.
            while u not in seen:
                seen.add(u)
                if var[u] >= n:  # a residual or a constant (its level is past every variable)
                    found.append(u)
                    break
                layer.append(u)
                walked += 1
                if walked & 4095 == 0:
                    self.budget.check()
                w = hi[u]
                if w not in seen:
                    stack.append(w)
                u = lo[u]
        return found


def _balanced(op: Callable[[int, int], int], parts: list[int]) -> int:
    """``parts[0] op parts[1] op ...`` combined pairwise, as a balanced tree: the
    intermediate diagrams of a long conjunction stay smaller than in a left fold."""
    while len(parts) > 1:
        paired = [op(parts[k], parts[k + 1]) for k in range(0, len(parts) - 1, 2)]
        if len(parts) % 2:
            paired.append(parts[-1])
        parts = paired
    return parts[0]


class _AtomLayer:
    """The atom layers of all states' unfoldings as one DAG, children before parents.

    Node k is ``(var[k], lo[k], hi[k])``; a child ``c < 0`` is the leaf of state
    ``-1 - c``. Relabelling the leaves by class gives each state's signature.
    """

    def __init__(self, prog: _Progression, roots: Sequence[int], leaf_state: dict[int, int]):
        b = prog.bdd
        var, lo, hi = b.var, b.lo, b.hi
        #: Whether no two leaves are the same state: the layer, leaves read as states, is
        #: then a reduced diagram (distinct BDD nodes stay distinct).
        self.injective = len(set(leaf_state.values())) == len(leaf_state)
        n_nodes = len(prog.layer_nodes())
        self.vectorised = n_nodes >= max(1, _VECTOR_MIN_NODES)
        if self.vectorised:
            self._translate_vectorised(prog, roots, leaf_state)
            return
        # A BDD node is made after its children, so node order is a topological order.
        inner = sorted(prog.layer_nodes())
        ref = {u: -1 - s for u, s in leaf_state.items()}
        ref.update((u, k) for k, u in enumerate(inner))
        self.var: list[int] = [var[u] for u in inner]
        self.lo: list[int] = [ref[lo[u]] for u in inner]
        self.hi: list[int] = [ref[hi[u]] for u in inner]
        self.roots: list[int] = [ref[r] for r in roots]

    def _translate_vectorised(
        self, prog: _Progression, roots: Sequence[int], leaf_state: dict[int, int]
    ) -> None:
        """:meth:`__init__`'s renumbering on arrays: BDD node -> layer index, or
        ``-1 - state`` for a leaf."""
        b = prog.bdd
        nodes = np.sort(np.asarray(prog.layer_nodes(), dtype=np.int64))
        ref = np.zeros(len(b), dtype=np.int64)
        leaves = np.fromiter(leaf_state.keys(), dtype=np.int64, count=len(leaf_state))
        states = np.fromiter(leaf_state.values(), dtype=np.int64, count=len(leaf_state))
        ref[leaves] = -1 - states
        ref[nodes] = np.arange(len(nodes), dtype=np.int64)
        self.var_a = np.asarray(b.var, dtype=np.int64)[nodes]
        self.lo_a = ref[np.asarray(b.lo, dtype=np.int64)[nodes]]
        self.hi_a = ref[np.asarray(b.hi, dtype=np.int64)[nodes]]
        self.roots_a = ref[np.asarray(roots, dtype=np.int64)]
        self.var = self.var_a.tolist()
        self.lo = self.lo_a.tolist()
        self.hi = self.hi_a.tolist()
        self.roots = self.roots_a.tolist()

    def refine(self, classes: list[int], tick: Callable[[], None]) -> _Minimal:
        """Moore refinement from the partition ``classes`` to the coarsest stable one:
        the class of each state, numbered by first state, and the signature diagram
        (leaves ``-1 - class``) with each state's signature in it.

        A partition into singletons is stable without another round; the signatures of
        a round that changed nothing are the final ones; and a partition into singletons
        whose leaves are distinct states has the layer itself as its diagram."""
        if self.vectorised:
            return self._refine_vectorised(classes, tick)
        n_states = len(self.roots)
        n_classes = len(set(classes))
        last: tuple[list[int], list[tuple[int, int, int]]] | None = None
        while n_classes < n_states:
            sigs, nodes = self.signatures(classes)
            index: dict[tuple[int, int], int] = {}
            new = [index.setdefault((c, g), len(index)) for c, g in zip(classes, sigs, strict=True)]
            tick()
            if len(index) == n_classes:
                if new == classes:
                    last = sigs, nodes
                classes = new
                break
            classes, n_classes = new, len(index)
        else:
            classes = list(range(n_states))
            if self.injective:
                return _Minimal(classes, self.var, self.lo, self.hi, self.roots)
        sigs, nodes = last if last is not None else self.signatures(classes)
        return _Minimal(
            classes,
            [v for v, _, _ in nodes],
            [a for _, a, _ in nodes],
            [c for _, _, c in nodes],
            sigs,
        )

    def signatures(self, classes: Sequence[int]) -> tuple[list[int], list[tuple[int, int, int]]]:
        """Each state's transition function with targets replaced by their class: a
        reduced diagram, so equal functions are equal integers (leaves ``-1 - class``)."""
        unique: dict[tuple[int, int, int], int] = {}
        nodes: list[tuple[int, int, int]] = []
        lab: list[int] = []
        var, lo, hi = self.var, self.lo, self.hi
        for k in range(len(var)):
            a, c = lo[k], hi[k]
            a = lab[a] if a >= 0 else -1 - classes[-1 - a]
            c = lab[c] if c >= 0 else -1 - classes[-1 - c]
            if a == c:
                lab.append(a)
                continue
            key = (var[k], a, c)
            u = unique.get(key)
            if u is None:
                u = len(nodes)
                nodes.append(key)
                unique[key] = u
            lab.append(u)
        sigs = [lab[r] if r >= 0 else -1 - classes[-1 - r] for r in self.roots]
        return sigs, nodes

    def _refine_vectorised(self, classes_in: list[int], tick: Callable[[], None]) -> _Minimal:
        """:meth:`refine` with each round's relabelling done one atom level at a time on
        arrays: in an ordered diagram a node's children test later atoms (or are
        leaves), so the levels are processed from the last atom up, and the nodes of
        one level are made unique by sorting their (lo, hi) labels."""
        var, lo, hi, roots = self.var_a, self.lo_a, self.hi_a, self.roots_a
        levels = [(v, np.flatnonzero(var == v)) for v in sorted(set(self.var), reverse=True)]
        lo_node, lo_leaf, lo_is_node = np.maximum(lo, 0), np.maximum(-1 - lo, 0), lo >= 0
        hi_node, hi_leaf, hi_is_node = np.maximum(hi, 0), np.maximum(-1 - hi, 0), hi >= 0
        root_node, root_leaf = np.maximum(roots, 0), np.maximum(-1 - roots, 0)
        n_states = len(roots)
        lab = np.empty(len(var), dtype=np.int64)

        def signatures(classes: np.ndarray) -> tuple[np.ndarray, int, _Levels]:
            leaf = -1 - classes
            made: _Levels = []
            n_made = 0
            span = len(var) + len(classes) + 1
            for v, idx in levels:
                a = np.where(lo_is_node[idx], lab[lo_node[idx]], leaf[lo_leaf[idx]])
                c = np.where(hi_is_node[idx], lab[hi_node[idx]], leaf[hi_leaf[idx]])
                out = a.copy()
                diff = np.flatnonzero(a != c)
                if len(diff):
                    key = (a[diff] + len(classes)) * span + (c[diff] + len(classes))
                    uniq, _, inverse = _unique(key)
                    out[diff] = n_made + inverse
                    n_made += len(uniq)
                    made.append((v, uniq // span - len(classes), uniq % span - len(classes)))
                lab[idx] = out
            sigs = np.where(roots >= 0, lab[root_node], leaf[root_leaf])
            return sigs, n_made, made

        classes = np.asarray(classes_in, dtype=np.int64)
        n_classes = len(set(classes_in))
        last: tuple[np.ndarray, _Levels] | None = None
        while n_classes < n_states:
            sigs, n_made, made = signatures(classes)
            key = classes * (n_made + len(classes) + 1) + (sigs + len(classes))
            uniq, first, inverse = _unique(key)
            rank = np.empty(len(uniq), dtype=np.int64)
            rank[np.argsort(first)] = np.arange(len(uniq))
            new = rank[inverse]
            tick()
            if len(uniq) == n_classes:
                if np.array_equal(new, classes):
                    last = sigs, made
                classes = new
                break
            classes, n_classes = new, len(uniq)
        else:
            if self.injective:
                return _Minimal(list(range(n_states)), self.var, self.lo, self.hi, self.roots)
            classes = np.arange(n_states, dtype=np.int64)
        if last is None:
            sigs, _, made = signatures(classes)
        else:
            sigs, made = last
        if made:
            out_var = np.concatenate([np.full(len(a), v, dtype=np.int64) for v, a, _ in made])
            out_lo = np.concatenate([a for _, a, _ in made])
            out_hi = np.concatenate([c for _, _, c in made])
        else:
            out_var = out_lo = out_hi = np.zeros(0, dtype=np.int64)
        return _Minimal(
            classes.tolist(), out_var.tolist(), out_lo.tolist(), out_hi.tolist(), sigs.tolist()
        )


#: The nodes one signature pass made, level by level: (atom, lo labels, hi labels).
_Levels = list[tuple[int, np.ndarray, np.ndarray]]


class _Minimal(NamedTuple):
    """The outcome of Moore refinement: each state's class (numbered by first state), the
    signature diagram (children before parents, leaves ``-1 - class``) and each state's
    signature in it."""

    classes: list[int]
    var: list[int]
    lo: list[int]
    hi: list[int]
    sigs: list[int]


def _unique(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct values of ``key`` in increasing order, the index of each one's first
    occurrence, and each element's position among them (``np.unique`` without its
    first-call import of ``numpy.ma``, 36 ms)."""
    order = np.argsort(key, kind="stable")
    ordered = key[order]
    new = np.empty(len(key), dtype=bool)
    new[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=new[1:])
    inverse = np.empty(len(key), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], order[new], inverse


def _count_cubes(diagram: GuardDiagram) -> int:
    """:meth:`GuardDiagram.n_cubes`, one atom level at a time on arrays for large diagrams
    (a node's children test later atoms, so the levels are counted from the last atom
    up). The counts are floating point, exact while the total is below 2^52; past that
    the exact count is taken."""
    if len(diagram.var) < max(1, _VECTOR_MIN_NODES):
        return diagram.n_cubes()
    var = np.asarray(diagram.var, dtype=np.int64)
    lo = np.asarray(diagram.lo, dtype=np.int64)
    hi = np.asarray(diagram.hi, dtype=np.int64)
    roots = np.asarray(diagram.roots, dtype=np.int64)
    count = np.zeros(len(var), dtype=np.float64)
    order = np.argsort(-var, kind="stable")
    bounds = np.flatnonzero(np.diff(var[order])) + 1
    for idx in np.split(order, bounds):
        a, c = lo[idx], hi[idx]
        count[idx] = np.where(a < 0, 1.0, count[np.maximum(a, 0)]) + np.where(
            c < 0, 1.0, count[np.maximum(c, 0)]
        )
    total = float(np.where(roots < 0, 1.0, count[np.maximum(roots, 0)]).sum())
    return int(total) if total < 2.0**52 else diagram.n_cubes()


#: Atom-layer nodes [count] from which Moore refinement runs on arrays.
_VECTOR_MIN_NODES = 4096


def merge_cubes(cubes: Sequence[Cube], limit: int = 64) -> tuple[Cube, ...]:
    """A smaller cover of the same symbols: adjacent cubes merged, subsumed ones dropped.

    Two cubes that differ in one fixed entry merge into one with -1 there (the consensus
    step of Quine-McCluskey), found by hashing each cube with that entry blanked (only
    entries where the cubes differ are tried); repeated to a fixed point. Covers larger
    than ``limit`` are returned unchanged (the result is a readability aid, not a
    minimum).
    """
    if len(cubes) == 1:
        return (cubes[0],)
    current = set(cubes)
    if len(current) > limit:
        return tuple(dict.fromkeys(cubes))
    changed = True
    while changed and len(current) > 1:
        changed = False
        width = len(next(iter(current)))
        varying = [k for k in range(width) if len({c[k] for c in current}) > 1]
        for k in varying:
            groups: dict[Cube, Cube] = {}
            for c in list(current):
                if c[k] == -1:
                    continue
                blank = (*c[:k], -1, *c[k + 1 :])
                other = groups.get(blank)
                if other is None:
                    groups[blank] = c
                elif other != c and other in current and c in current:
                    current.discard(other)
                    current.discard(c)
                    current.add(blank)
                    changed = True
    ordered = sorted(current, key=lambda c: tuple(2 if x == -1 else x for x in c))
    ordered = [c for c in ordered if not any(_subsumes(d, c) for d in ordered)]
    return tuple(ordered)


def _subsumes(big: Cube, small: Cube) -> bool:
    return big != small and all(x == -1 or x == y for x, y in zip(big, small, strict=True))


def compile_ltlf(
    formula: Formula | str,
    atoms: Sequence[str] | None = None,
    *,
    limits: CompileLimits | None = None,
) -> Dfa:
    """The minimal complete DFA of an LTLf formula (finite-trace semantics).

    ``atoms`` fixes the alphabet and the order of cube entries; by default the formula's
    atoms in order of first occurrence. Atoms listed but absent from the formula are
    don't-cares. States are numbered in the order the exploration first reached them
    (breadth-first over residuals), the initial state 0.
    ``limits`` bounds the work (default :class:`CompileLimits`); past a bound the
    compilation stops with :class:`FormulaTooLarge`.
    """
    budget = _Budget(limits if limits is not None else CompileLimits())
    f = parse(formula) if isinstance(formula, str) else formula
    own = atoms_of(f)
    alphabet = tuple(atoms) if atoms is not None else own
    if len(set(alphabet)) != len(alphabet):
        raise ValueError(f"repeated atoms in {alphabet}")
    missing = [a for a in own if a not in alphabet]
    if missing:
        raise ValueError(f"formula atoms {missing} are not in the alphabet {list(alphabet)}")
    old_limit = sys.getrecursionlimit()
    try:
        return _compile(f, alphabet, budget, old_limit)
    except MemoryError:
        raise budget.refuse("out of memory") from None
    except RecursionError:
        raise budget.refuse("too many BDD variables for the interpreter's stack") from None
    finally:
        sys.setrecursionlimit(old_limit)


def _compile(f: Formula, alphabet: tuple[str, ...], budget: _Budget, base_limit: int) -> Dfa:
    prog = _Progression(alphabet, budget)
    g = prune_by_end_values(nnf(f), alphabet, on_grow=budget.check)
    budget.check()
    prog.declare_obligations(g)
    # BDD operations recurse once per variable level.
    sys.setrecursionlimit(max(base_limit, 3 * (len(alphabet) + len(prog._obligations)) + 1000))
    prog.build_constraint()
    budget.check()
    # State 0 is the formula itself; the others are residuals, keyed by u ∧ C. A residual
    # whose transition function and acceptance are a known state's is that state.
    roots: list[int] = [prog.initial(g)]
    final: list[bool] = [holds_on_empty(f)]
    budget.add_state()
    state_of: dict[int, int] = {}
    by_behaviour: dict[tuple[int, bool], int] = {(roots[0], final[0]): 0}
    leaf_state: dict[int, int] = {}
    i = 0
    while i < len(roots):
        for u in prog.cut(roots[i]):
            key = prog.canonical(u)
            s = state_of.get(key)
            if s is None:
                root, ends = prog.successor(key), prog.final(u)
                s = by_behaviour.get((root, ends))
                if s is None:
                    budget.add_state()
                    s = by_behaviour[root, ends] = len(roots)
                    roots.append(root)
                    final.append(ends)
                state_of[key] = s
            leaf_state[u] = s
        i += 1

    budget.check()
    layer = _AtomLayer(prog, roots, leaf_state)
    budget.check()
    # Every round checks the bounds: a round of a large automaton takes long.
    minimal = layer.refine([1 if acc else 0 for acc in final], budget.check)
    classes, sigs = minimal.classes, minimal.sigs
    n_classes = max(classes) + 1
    representative: dict[int, int] = {}
    for s, c in enumerate(classes):
        representative.setdefault(c, s)
    # Classes are numbered in the order of their first explored state: 0 is the initial.
    diagram = GuardDiagram(
        minimal.var, minimal.lo, minimal.hi, [sigs[representative[c]] for c in range(n_classes)]
    )
    accepting = frozenset(c for c in range(n_classes) if final[representative[c]])
    n_cubes = _count_cubes(diagram)
    if n_cubes > budget.limits.max_cubes:
        raise budget.refuse(f"{n_cubes} guard cubes, limit {budget.limits.max_cubes}")
    if n_classes > MERGE_MAX_STATES or n_cubes > MERGE_MAX_CUBES:
        return Dfa.from_diagram(alphabet, 0, accepting, diagram)
    edges: list[tuple[Edge, ...]] = []
    for q in range(n_classes):
        paths = diagram.paths(q, len(alphabet))
        edges.append(tuple(Edge(t, merge_cubes(paths[t])) for t in sorted(paths)))
    return Dfa(alphabet, 0, accepting, tuple(edges), diagram)
