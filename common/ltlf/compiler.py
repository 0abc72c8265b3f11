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
5. Moore partition refinement minimises the automaton; the signature of a state is its
   transition function with successors replaced by their classes, kept as a reduced
   multi-terminal decision diagram over the atoms, so equal signatures are equal keys.

Transitions are never enumerated over 2^|AP|: the guards come out of the diagrams as
disjoint cubes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from common.ltlf.bdd import FALSE, TRUE, Bdd
from common.ltlf.dfa import Cube, Dfa, Edge
from common.ltlf.parser import parse
from common.ltlf.semantics import holds_on_empty, nnf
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


class _Progression:
    """The symbolic unfoldings of one formula over one atom order."""

    def __init__(self, atoms: Sequence[str]) -> None:
        self.bdd = Bdd()
        self.n_atoms = len(atoms)
        self.atom_var = {a: i for i, a in enumerate(atoms)}
        self._obligation_var: dict[tuple[bool, Formula], int] = {}
        self._obligations: list[tuple[bool, Formula]] = []
        self._unfold: dict[Formula, int] = {}
        self._compose: dict[int, int] = {}

    def obligation(self, strong: bool, f: Formula) -> int:
        key = (strong, f)
        v = self._obligation_var.get(key)
        if v is None:
            v = self.n_atoms + len(self._obligations)
            self._obligations.append(key)
            self._obligation_var[key] = v
        return self.bdd.variable(v)

    def unfold(self, f: Formula) -> int:
        r = self._unfold.get(f)
        if r is None:
            r = self._unfold_uncached(f)
            self._unfold[f] = r
        return r

    def _unfold_uncached(self, f: Formula) -> int:
        b = self.bdd
        if isinstance(f, TrueF):
            return TRUE
        if isinstance(f, FalseF):
            return FALSE
        if isinstance(f, Atom):
            return b.variable(self.atom_var[f.name])
        if isinstance(f, Not):  # NNF: the operand is an atom
            return b.neg(self.unfold(f.operand))
        if isinstance(f, And):
            return b.and_(self.unfold(f.left), self.unfold(f.right))
        if isinstance(f, Or):
            return b.or_(self.unfold(f.left), self.unfold(f.right))
        if isinstance(f, Next):
            return self.obligation(True, f.operand)
        if isinstance(f, WeakNext):
            return self.obligation(False, f.operand)
        if isinstance(f, Eventually):
            return b.or_(self.unfold(f.operand), self.obligation(True, f))
        if isinstance(f, Always):
            return b.and_(self.unfold(f.operand), self.obligation(False, f))
        if isinstance(f, Until):
            later = b.and_(self.unfold(f.left), self.obligation(True, f))
            return b.or_(self.unfold(f.right), later)
        if isinstance(f, Release):
            later = b.or_(self.unfold(f.left), self.obligation(False, f))
            return b.and_(self.unfold(f.right), later)
        if isinstance(f, WeakUntil):
            later = b.and_(self.unfold(f.left), self.obligation(False, f))
            return b.or_(self.unfold(f.right), later)
        raise TypeError(f"not in negation normal form: {f!r}")

    def compose(self, u: int) -> int:
        """Unfolding of a residual: each obligation replaced by its operand's unfolding."""
        b = self.bdd
        if u <= TRUE:
            return u
        r = self._compose.get(u)
        if r is None:
            _, f = self._obligations[b.var[u] - self.n_atoms]
            r = b.ite(self.unfold(f), self.compose(b.hi[u]), self.compose(b.lo[u]))
            self._compose[u] = r
        return r

    def final(self, u: int) -> bool:
        """Whether a residual holds at the end of the trace (N false, WN true)."""
        b = self.bdd
        while u > TRUE:
            strong, _ = self._obligations[b.var[u] - self.n_atoms]
            u = b.lo[u] if strong else b.hi[u]
        return u == TRUE

    def cut(self, root: int) -> list[int]:
        """The residuals below the atom layer of ``root``, in depth-first (false-first) order."""
        b, n = self.bdd, self.n_atoms
        found: dict[int, None] = {}
        seen: set[int] = set()
        stack = [root]
        while stack:
            u = stack.pop()
            if u in seen:
                continue
            seen.add(u)
            if u <= TRUE or b.var[u] >= n:
                found.setdefault(u, None)
            else:
                stack.append(b.hi[u])
                stack.append(b.lo[u])
        return list(found)


class _Multiterminal:
    """Reduced decision diagrams over the atoms with integer leaves (-1 - class)."""

    def __init__(self) -> None:
        self.nodes: list[tuple[int, int, int]] = []
        self._unique: dict[tuple[int, int, int], int] = {}

    def mk(self, v: int, lo: int, hi: int) -> int:
        if lo == hi:
            return lo
        key = (v, lo, hi)
        u = self._unique.get(key)
        if u is None:
            u = len(self.nodes)
            self.nodes.append(key)
            self._unique[key] = u
        return u


def _relabel(
    prog: _Progression,
    roots: Sequence[int],
    leaf_class: dict[int, int],
) -> tuple[_Multiterminal, list[int]]:
    """Each root's atom layer with residual leaves replaced by their class."""
    b, n = prog.bdd, prog.n_atoms
    mt = _Multiterminal()
    memo: dict[int, int] = {}

    def go(u: int) -> int:
        r = memo.get(u)
        if r is None:
            if u <= TRUE or b.var[u] >= n:
                r = -1 - leaf_class[u]
            else:
                r = mt.mk(b.var[u], go(b.lo[u]), go(b.hi[u]))
            memo[u] = r
        return r

    return mt, [go(root) for root in roots]


def _paths(mt: _Multiterminal, root: int, n_atoms: int) -> dict[int, list[Cube]]:
    """Leaf class -> disjoint cubes of the paths reaching it, false branches first."""
    out: dict[int, list[Cube]] = {}
    cube = [-1] * n_atoms

    def go(u: int) -> None:
        if u < 0:
            out.setdefault(-1 - u, []).append(tuple(cube))
            return
        v, lo, hi = mt.nodes[u]
        cube[v] = 0
        go(lo)
        cube[v] = 1
        go(hi)
        cube[v] = -1

    go(root)
    return out


def merge_cubes(cubes: Sequence[Cube], limit: int = 64) -> tuple[Cube, ...]:
    """A smaller cover of the same symbols: adjacent cubes merged, subsumed ones dropped.

    Two cubes that differ in one fixed entry merge into one with -1 there (the consensus
    step of Quine-McCluskey); repeated to a fixed point. Covers larger than ``limit``
    are returned unchanged (the result is a readability aid, not a minimum).
    """
    if len(cubes) == 1:
        return (cubes[0],)
    current = list(dict.fromkeys(cubes))
    if len(current) > limit:
        return tuple(current)
    changed = True
    while changed:
        changed = False
        for i in range(len(current)):
            for j in range(i + 1, len(current)):
                a, b = current[i], current[j]
                diff = [k for k in range(len(a)) if a[k] != b[k]]
                if len(diff) == 1 and a[diff[0]] != -1 and b[diff[0]] != -1:
                    merged = list(a)
                    merged[diff[0]] = -1
                    current[i] = tuple(merged)
                    del current[j]
                    changed = True
                    break
            if changed:
                break
        current = [
            c
            for k, c in enumerate(current)
            if not any(k != m and _subsumes(d, c) for m, d in enumerate(current))
        ]
    return tuple(current)


def _subsumes(big: Cube, small: Cube) -> bool:
    return big != small and all(x == -1 or x == y for x, y in zip(big, small, strict=True))


def compile_ltlf(formula: Formula | str, atoms: Sequence[str] | None = None) -> Dfa:
    """The minimal complete DFA of an LTLf formula (finite-trace semantics).

    ``atoms`` fixes the alphabet and the order of cube entries; by default the formula's
    atoms in order of first occurrence. Atoms listed but absent from the formula are
    don't-cares. States are numbered breadth-first from the initial state 0.
    """
    f = parse(formula) if isinstance(formula, str) else formula
    alphabet = tuple(atoms) if atoms is not None else atoms_of(f)
    if len(set(alphabet)) != len(alphabet):
        raise ValueError(f"repeated atoms in {alphabet}")
    missing = [a for a in atoms_of(f) if a not in alphabet]
    if missing:
        raise ValueError(f"formula atoms {missing} are not in the alphabet {list(alphabet)}")

    prog = _Progression(alphabet)
    g = nnf(f)
    # State 0 is the formula itself; the others are residual BDD nodes.
    roots: list[int] = [prog.unfold(g)]
    final: list[bool] = [holds_on_empty(f)]
    residual_state: dict[int, int] = {}
    i = 0
    while i < len(roots):
        for u in prog.cut(roots[i]):
            if u not in residual_state:
                residual_state[u] = len(roots)
                roots.append(prog.compose(u))
                final.append(prog.final(u))
        i += 1

    # Moore refinement.
    classes = [1 if acc else 0 for acc in final]
    n_classes = len(set(classes))
    while True:
        leaf_class = {u: classes[s] for u, s in residual_state.items()}
        _, sigs = _relabel(prog, roots, leaf_class)
        index: dict[tuple[int, int], int] = {}
        new = [index.setdefault((classes[s], sigs[s]), len(index)) for s in range(len(roots))]
        classes = new
        if len(index) == n_classes:
            break
        n_classes = len(index)

    leaf_class = {u: classes[s] for u, s in residual_state.items()}
    mt, sigs = _relabel(prog, roots, leaf_class)
    representative: dict[int, int] = {}
    for s, c in enumerate(classes):
        representative.setdefault(c, s)

    # Breadth-first numbering from the initial class.
    order: dict[int, int] = {classes[0]: 0}
    paths: dict[int, dict[int, list[Cube]]] = {}
    queue = deque([classes[0]])
    while queue:
        c = queue.popleft()
        paths[c] = _paths(mt, sigs[representative[c]], len(alphabet))
        for target in paths[c]:
            if target not in order:
                order[target] = len(order)
                queue.append(target)

    edges: list[tuple[Edge, ...]] = [()] * len(order)
    accepting: set[int] = set()
    for c, q in order.items():
        out = sorted(paths[c].items(), key=lambda item: order[item[0]])
        edges[q] = tuple(Edge(order[t], merge_cubes(cubes)) for t, cubes in out)
        if final[representative[c]]:
            accepting.add(q)
    return Dfa(atoms=alphabet, initial=0, accepting=frozenset(accepting), edges=tuple(edges))
