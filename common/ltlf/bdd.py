"""A small reduced ordered binary decision diagram (ROBDD) package (Bryant 1986).

Used by the LTLf compiler: BDDs are canonical, so two Boolean functions are equal iff
their nodes are the same integer. Nodes ``0`` and ``1`` are the constants; a variable
with a smaller index is tested closer to the root. A :class:`Bdd` owns its node table
and operation caches; nothing is shared between instances.

The operations recurse once per variable level (never deeper than the number of
variables); ``on_grow`` is called every ``grow_step`` new nodes, so a caller can bound
the time and memory one operation takes (by raising from it).
"""

from __future__ import annotations

from collections.abc import Callable

FALSE = 0
TRUE = 1
_TERMINAL_VAR = 1 << 30
#: Node indices [count] stay below this, so that two fit in one int key.
_MAX_NODES = 1 << 32


class Bdd:
    """Node table and Boolean operations."""

    def __init__(
        self, on_grow: Callable[[int], None] | None = None, grow_step: int = 1 << 14
    ) -> None:
        self.on_grow = on_grow
        self.grow_step = grow_step
        self.var: list[int] = [_TERMINAL_VAR, _TERMINAL_VAR]
        self.lo: list[int] = [FALSE, TRUE]
        self.hi: list[int] = [FALSE, TRUE]
        # Keys pack node indices (below 2^32: _MAX_NODES) into one int: ints are cheaper
        # to hash than tuples and are not tracked by the garbage collector.
        self._unique: dict[int, int] = {}
        self._and: dict[int, int] = {}
        self._or: dict[int, int] = {}
        self._not: dict[int, int] = {}
        self._ite: dict[int, int] = {}
        self._restrict: dict[int, int] = {}

    def __len__(self) -> int:
        return len(self.var)

    def is_terminal(self, u: int) -> bool:
        return u <= TRUE

    def mk(self, v: int, lo: int, hi: int) -> int:
        """The node testing variable ``v`` (``lo`` if false, ``hi`` if true), reduced."""
        if lo == hi:
            return lo
        key = v << 64 | lo << 32 | hi
        u = self._unique.get(key)
        if u is None:
            u = len(self.var)
            self.var.append(v)
            self.lo.append(lo)
            self.hi.append(hi)
            self._unique[key] = u
            if u >= _MAX_NODES:
                raise MemoryError(f"{u} BDD nodes")
            if u % self.grow_step == 0 and self.on_grow is not None:
                self.on_grow(u)
        return u

    def variable(self, v: int) -> int:
        return self.mk(v, FALSE, TRUE)

    def neg(self, u: int) -> int:
        if u <= TRUE:
            return 1 - u
        r = self._not.get(u)
        if r is None:
            r = self.mk(self.var[u], self.neg(self.lo[u]), self.neg(self.hi[u]))
            self._not[u] = r
        return r

    def and_(self, u: int, w: int) -> int:
        if u == w:
            return u
        if u <= TRUE:
            return w if u == TRUE else FALSE
        if w <= TRUE:
            return u if w == TRUE else FALSE
        key = u << 32 | w if u < w else w << 32 | u
        r = self._and.get(key)
        if r is not None:
            return r
        var, lo, hi = self.var, self.lo, self.hi
        vu, vw = var[u], var[w]
        if vu == vw:
            r = self.mk(vu, self.and_(lo[u], lo[w]), self.and_(hi[u], hi[w]))
        elif vu < vw:
            r = self.mk(vu, self.and_(lo[u], w), self.and_(hi[u], w))
        else:
            r = self.mk(vw, self.and_(u, lo[w]), self.and_(u, hi[w]))
        self._and[key] = r
        return r

    def or_(self, u: int, w: int) -> int:
        if u == w:
            return u
        if u <= TRUE:
            return TRUE if u == TRUE else w
        if w <= TRUE:
            return TRUE if w == TRUE else u
        key = u << 32 | w if u < w else w << 32 | u
        r = self._or.get(key)
        if r is not None:
            return r
        var, lo, hi = self.var, self.lo, self.hi
        vu, vw = var[u], var[w]
        if vu == vw:
            r = self.mk(vu, self.or_(lo[u], lo[w]), self.or_(hi[u], hi[w]))
        elif vu < vw:
            r = self.mk(vu, self.or_(lo[u], w), self.or_(hi[u], w))
        else:
            r = self.mk(vw, self.or_(u, lo[w]), self.or_(u, hi[w]))
        self._or[key] = r
        return r

    def ite(self, f: int, g: int, h: int) -> int:
        """if f then g else h."""
        if f == TRUE:
            return g
        if f == FALSE:
            return h
        if g == h:
            return g
        if g == TRUE:
            return f if h == FALSE else self.or_(f, h)
        if h == FALSE:
            return self.and_(f, g)
        key = f << 64 | g << 32 | h
        r = self._ite.get(key)
        if r is None:
            var, lo, hi = self.var, self.lo, self.hi
            vf, vg, vh = var[f], var[g], var[h]
            v = vf if vf < vg else vg
            if vh < v:
                v = vh
            if vf == v:
                f0, f1 = lo[f], hi[f]
            else:
                f0 = f1 = f
            if vg == v:
                g0, g1 = lo[g], hi[g]
            else:
                g0 = g1 = g
            if vh == v:
                h0, h1 = lo[h], hi[h]
            else:
                h0 = h1 = h
            r = self.mk(v, self.ite(f0, g0, h0), self.ite(f1, g1, h1))
            self._ite[key] = r
        return r

    def restrict(self, f: int, care: int) -> int:
        """A function equal to ``f`` wherever ``care`` holds, usually smaller (the
        generalised cofactor "restrict" of Coudert & Madre 1990); ``f`` if care is FALSE."""
        if care in (TRUE, FALSE) or f <= TRUE:
            return f
        key = f << 32 | care
        r = self._restrict.get(key)
        if r is None:
            vf, vc = self.var[f], self.var[care]
            c0, c1 = self.lo[care], self.hi[care]
            if vc < vf:  # care tests a variable f does not depend on: quantify it out
                if c1 == FALSE:
                    r = self.restrict(f, c0)
                elif c0 == FALSE:
                    r = self.restrict(f, c1)
                else:
                    r = self.restrict(f, self.or_(c0, c1))
            else:
                f0, f1 = self.lo[f], self.hi[f]
                if vc > vf:
                    c0 = c1 = care
                if c0 == FALSE:
                    r = self.restrict(f1, c1)
                elif c1 == FALSE:
                    r = self.restrict(f0, c0)
                else:
                    r = self.mk(vf, self.restrict(f0, c0), self.restrict(f1, c1))
            self._restrict[key] = r
        return r

    def evaluate(self, u: int, true_vars: set[int] | frozenset[int]) -> bool:
        """Value of the function when exactly ``true_vars`` are true."""
        while u > TRUE:
            u = self.hi[u] if self.var[u] in true_vars else self.lo[u]
        return u == TRUE
