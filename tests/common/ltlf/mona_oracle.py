"""The external compiler used as a test oracle: LTLf2DFA's translation to MONA, run by MONA.

LTLf2DFA 2.0.0 turns an LTLf formula into a MONA program (monadic second-order logic over
finite strings); MONA (the Debian package) compiles it to a minimal DFA. We run MONA
ourselves on a private file instead of calling ``to_dfa`` (which writes one shared file
inside site-packages and then spends most of its time simplifying guards with sympy),
and read the automaton from MONA's raw output:

- ``DFA for formula with free variables: A B`` gives the bit order of the guards;
- state 0 is MONA's pre-initial state: its transition leads to the real initial state
  (to itself when the formula is unsatisfiable);
- the automaton is complete, the rejecting sink included.

LTLf2DFA has no ``W``: ``f W g`` is expanded to ``(f U g) | G f`` first.
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.ltlf.semantics import postorder
from common.ltlf.syntax import (
    Always,
    Binary,
    Formula,
    Nary,
    Not,
    Or,
    Unary,
    Until,
    WeakUntil,
    to_text,
)

MONA = shutil.which("mona")


def expand_weak_until(f: Formula) -> Formula:
    def build(g: Formula, value: Callable[[Formula], Formula]) -> Formula:
        if isinstance(g, WeakUntil):
            left, right = value(g.left), value(g.right)
            return Or(Until(left, right), Always(left))
        if isinstance(g, Not):
            return Not(value(g.operand))
        if isinstance(g, Unary):
            return type(g)(value(g.operand))
        if isinstance(g, Nary):
            return type(g)(*(value(c) for c in g.operands))
        if isinstance(g, Binary):
            return type(g)(value(g.left), value(g.right))
        return g

    return postorder(f, lambda g: g.children(), build)


@functools.cache
def _ltlf2dfa_parser() -> Any:
    from ltlf2dfa.parser.ltlf import LTLfParser

    return LTLfParser()


def mona_program(f: Formula) -> str:
    """LTLf2DFA's MONA encoding of ``f``."""
    from ltlf2dfa.base import MonaProgram

    text = to_text(expand_weak_until(f), full_parens=True)
    program: str = MonaProgram(_ltlf2dfa_parser()(text)).mona_program()
    return program


@dataclass(frozen=True)
class MonaDfa:
    """MONA's automaton without its pre-initial state."""

    variables: tuple[str, ...]  # lower-case atom names, guard bit order
    initial: int
    accepting: frozenset[int]
    transitions: dict[int, list[tuple[str, int]]]  # state -> (pattern over 0/1/X, target)

    def step(self, q: int, symbol: frozenset[str]) -> int:
        bits = ["1" if v in symbol else "0" for v in self.variables]
        for pattern, target in self.transitions[q]:
            if all(p in ("X", b) for p, b in zip(pattern, bits, strict=True)):
                return target
        raise ValueError(f"MONA DFA incomplete at {q} for {sorted(symbol)}")

    def reachable_states(self) -> set[int]:
        seen = {self.initial}
        stack = [self.initial]
        while stack:
            q = stack.pop()
            for _, t in self.transitions[q]:
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return seen


def parse_mona_output(text: str) -> MonaDfa:
    free = re.search(r"DFA for formula with free variables:[ \t]*(.*)", text)
    accepting = re.search(r"Accepting states:[ \t]*(.*)", text)
    if free is None or accepting is None:
        raise ValueError(f"unexpected MONA output:\n{text[:2000]}")
    variables = tuple(v.lower() for v in free.group(1).split())
    transitions: dict[int, list[tuple[str, int]]] = {}
    for m in re.finditer(r"^State (\d+): ([01X]*) -> state (\d+)$", text, re.MULTILINE):
        transitions.setdefault(int(m.group(1)), []).append((m.group(2), int(m.group(3))))
    initial = transitions[0][0][1]
    return MonaDfa(
        variables=variables,
        initial=initial,
        accepting=frozenset(int(s) for s in accepting.group(1).split()),
        transitions=transitions,
    )


def run_mona(program: str, timeout_s: float = 30.0) -> MonaDfa:
    """Compile a MONA program; raises ``subprocess.TimeoutExpired`` past ``timeout_s``."""
    if MONA is None:
        raise RuntimeError("mona is not installed")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "formula.mona"
        path.write_text(program, encoding="utf-8")
        done = subprocess.run(
            [MONA, "-q", "-u", "-w", str(path)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    if done.returncode != 0:
        raise RuntimeError(f"mona failed ({done.returncode}): {done.stderr}")
    return parse_mona_output(done.stdout)
