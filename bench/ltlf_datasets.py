"""``coexplore bench ltlf --datasets DIR``: every formula file under DIR compiled by
our compiler and by MONA alone, CPU time per formula, and the languages compared.

Files: ``*.ltlf`` hold one formula in lydia/Spot syntax (``X[!]`` strong next, ``X``
weak); ``*.mona`` files whose first line is ``#<formula>`` (lydia's ``ltlf_1`` set) hold
it in LTLf2DFA syntax (``X`` strong) — see :mod:`common.ltlf.dialects`; ``--syntax``
overrides the choice. A family is a directory; files are taken in name order, so the
last one a tool finishes is the largest instance of a scaling series.

- Ours runs in a worker process (CPU time of ``compile_ltlf`` by ``time.process_time``)
  under :class:`~common.ltlf.params.CompileLimits` (``--timeout`` s, ``--memory-gb``),
  and the worker under the same address-space limit; a dead or silent worker counts as
  a failure and is restarted.
- MONA compiles LTLf2DFA's MONA program of the same parsed formula (the translation is
  not timed); its CPU time is the child's rusage, under ``RLIMIT_CPU``/``RLIMIT_AS``, of
  ``mona -q -u -n`` (the minimal automaton, not analysed, not printed: ours is timed to
  an automaton whose guards are written out only when read). A second, untimed run with
  ``-w`` prints the automaton for the oracle; its CPU time is reported as well.
- Oracle: where both finish, the two minimal automata must be isomorphic (same
  acceptance of every trace, the empty one included, and equal state counts, MONA's
  pre-initial state not counted): exactly with BDDs of the guards, or on random symbols
  for automata with very many guard cubes (:func:`same_language`).

Medians and 95th percentiles are over every attempted formula of a family, a failure
counting as the time limit (a lower bound for the tool that failed).
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import resource
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common.ltlf.bdd import FALSE, TRUE, Bdd
from common.ltlf.dfa import GuardDiagram
from common.ltlf.dialects import Dialect, parse_dialect
from common.ltlf.parser import LtlfSyntaxError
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

REPO = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class FormulaFile:
    family: str
    name: str
    path: Path
    dialect: Dialect
    text: str


def discover(root: Path, syntax: str = "auto") -> list[FormulaFile]:
    """The formula files under ``root``, by family then name."""
    found: list[FormulaFile] = []
    for path in sorted(root.rglob("*")):
        if not path.is_file():
            continue
        dialect: Dialect
        if path.suffix == ".ltlf":
            text, dialect = path.read_text(encoding="utf-8", errors="replace"), "lydia"
        elif path.suffix == ".mona":
            first = path.read_text(encoding="utf-8", errors="replace").split("\n", 1)[0]
            if not first.startswith("#"):
                continue
            text, dialect = first[1:], "ltlf2dfa"
        else:
            continue
        if syntax != "auto":
            dialect = syntax  # type: ignore[assignment]
        family = str(path.parent.relative_to(root)) if path.parent != root else root.name
        found.append(FormulaFile(family, path.stem, path, dialect, text))
    return found


# -- the oracle ------------------------------------------------------------------------


def expand_weak_until(f: Formula) -> Formula:
    """``f W g`` → ``(f U g) | G f`` (LTLf2DFA has no W)."""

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


def mona_program(f: Formula) -> str:
    """LTLf2DFA's MONA encoding of ``f``."""
    from ltlf2dfa.base import MonaProgram
    from ltlf2dfa.parser.ltlf import LTLfParser

    text = to_text(expand_weak_until(f), full_parens=True)
    program: str = MonaProgram(LTLfParser()(text)).mona_program()
    return program


@dataclass
class MonaDfa:
    """MONA's automaton without its pre-initial state; guards over ``variables``."""

    variables: tuple[str, ...]
    initial: int
    accepting: frozenset[int]
    transitions: dict[int, list[tuple[str, int]]]

    @property
    def n_states(self) -> int:
        seen = {self.initial}
        stack = [self.initial]
        while stack:
            q = stack.pop()
            for _, t in self.transitions.get(q, ()):
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return len(seen)


def parse_mona_output(text: str) -> MonaDfa:
    free = re.search(r"DFA for formula with free variables:[ \t]*(.*)", text)
    accepting = re.search(r"Accepting states:[ \t]*(.*)", text)
    if free is None or accepting is None:
        raise ValueError("unexpected MONA output")
    transitions: dict[int, list[tuple[str, int]]] = {}
    for m in re.finditer(r"^State (\d+): ([01X]*) -> state (\d+)$", text, re.MULTILINE):
        transitions.setdefault(int(m.group(1)), []).append((m.group(2), int(m.group(3))))
    return MonaDfa(
        variables=tuple(v.lower() for v in free.group(1).split()),
        initial=transitions[0][0][1],
        accepting=frozenset(int(s) for s in accepting.group(1).split()),
        transitions=transitions,
    )


def _cube_bdd(bdd: Bdd, lits: list[tuple[int, bool]]) -> int:
    node = TRUE
    for var, positive in sorted(lits, reverse=True):
        node = bdd.mk(var, FALSE, node) if positive else bdd.mk(var, node, FALSE)
    return node


#: Guards [cubes, both sides] up to which the language check is exact.
EXACT_MAX_CUBES = 60_000
#: Random symbols per state when the automata are too large for the exact check.
SAMPLED_SYMBOLS = 32


def _masks(lits: list[tuple[int, bool]]) -> tuple[int, int]:
    care = value = 0
    for i, positive in lits:
        care |= 1 << i
        if positive:
            value |= 1 << i
    return care, value


def same_language(
    ours: dict[str, Any], theirs: MonaDfa, budget_s: float, seed: int = 0
) -> str | None:
    """ "exact" or "sampled" if the two minimal automata are isomorphic (so accept the
    same traces, the empty one included), "" if not, None past ``budget_s``.

    The state map grows from the initial states: each of our edges is followed with one
    of its symbols in MONA's automaton, and the map must stay one-to-one and respect
    acceptance. Then, for automata with at most :data:`EXACT_MAX_CUBES` guard cubes, the
    guard towards each target is built as a BDD on both sides and must be the same node
    (exact); larger ones are compared on :data:`SAMPLED_SYMBOLS` random symbols per state.
    """
    atoms: list[str] = ours["atoms"]
    index = {a: i for i, a in enumerate(atoms)}
    order = [index.get(v, len(atoms) + k) for k, v in enumerate(theirs.variables)]
    # Our automaton as edges with cubes, or (too many cubes to ship) as its diagram.
    edges: list[list[tuple[int, list[list[int]]]]] = ours.get("edges") or []
    shipped: dict[str, list[int]] | None = ours.get("diagram")
    diagram = None if shipped is None else GuardDiagram(**shipped)
    accepting = set(ours["accepting"])
    deadline = time.monotonic() + budget_s
    n_cubes = sum(len(c) for out in edges for _, c in out)
    n_cubes += sum(len(out) for out in theirs.transitions.values())
    exact = diagram is None and n_cubes <= EXACT_MAX_CUBES

    def trie(paths: list[tuple[str, int]]) -> Any:
        # Paths of a decision diagram (disjoint, in one variable order): stepping a
        # symbol is a walk of O(variables).
        root: Any = {}
        for pat, t in paths:
            if not pat:
                return t
            node = root
            for ch in pat[:-1]:
                node = node.setdefault(ch, {})
            node[pat[-1]] = t
        return root

    def walk(node: Any, s: int, positions: list[int]) -> int:
        for i in positions:
            if isinstance(node, int):
                break
            node = node["X"] if "X" in node else node["1" if s >> i & 1 else "0"]
        assert isinstance(node, int)
        return node

    theirs_trie = {q: trie(out) for q, out in theirs.transitions.items()}
    our_positions = list(range(len(atoms)))
    ours_trie = [
        trie(
            [("".join("X" if v == -1 else str(v) for v in c), t) for t, cubes in out for c in cubes]
        )
        if not exact
        else None
        for out in edges
    ]

    def step_theirs(q: int, s: int) -> int:
        return walk(theirs_trie[q], s, order)

    def step_ours(p: int, s: int) -> int:
        if diagram is None:
            return walk(ours_trie[p], s, our_positions)
        return diagram.target(p, s)

    def first_symbol(cube: list[int]) -> int:
        return sum(1 << i for i, v in enumerate(cube) if v == 1)

    def targets_with_a_symbol(p: int) -> list[tuple[int, int]]:
        """Each target of our state p with one symbol that leads there."""
        if diagram is None:
            return [(t, first_symbol(cubes[0])) for t, cubes in edges[p]]
        return list(diagram.witnesses(p).items())

    phi = {ours["initial"]: theirs.initial}
    queue = deque([ours["initial"]])
    while queue:
        p = queue.popleft()
        q = phi[p]
        if (p in accepting) != (q in theirs.accepting):
            return ""
        if time.monotonic() > deadline:
            return None
        for t, symbol in targets_with_a_symbol(p):
            u = step_theirs(q, symbol)
            if t not in phi:
                phi[t] = u
                queue.append(t)
            elif phi[t] != u:
                return ""
    if len(set(phi.values())) != len(phi) or len(phi) != theirs.n_states:
        return ""

    if not exact:
        rng = random.Random(seed)
        width = max(order, default=0) + 1
        for p, q in phi.items():
            if time.monotonic() > deadline:
                return None
            for _ in range(SAMPLED_SYMBOLS):
                s = rng.getrandbits(max(width, 1))
                if phi[step_ours(p, s)] != step_theirs(q, s):
                    return ""
        return "sampled"

    bdd = Bdd()
    ours_masks = [
        [
            (t, [_masks([(i, v == 1) for i, v in enumerate(c) if v != -1]) for c in cubes])
            for t, cubes in out
        ]
        for out in edges
    ]
    theirs_masks = {
        q: [
            (_masks([(order[k], ch == "1") for k, ch in enumerate(pat) if ch != "X"]), t)
            for pat, t in out
        ]
        for q, out in theirs.transitions.items()
    }

    def guard(masks: list[tuple[int, int]]) -> int:
        g = FALSE
        for care, value in masks:
            node = TRUE
            for i in range(care.bit_length() - 1, -1, -1):
                if care >> i & 1:
                    node = bdd.mk(i, FALSE, node) if value >> i & 1 else bdd.mk(i, node, FALSE)
            g = bdd.or_(g, node)
        return g

    for p, q in phi.items():
        if time.monotonic() > deadline:
            return None
        theirs_guard: dict[int, list[tuple[int, int]]] = {}
        for mask, t in theirs_masks[q]:
            theirs_guard.setdefault(t, []).append(mask)
        for t, masks in ours_masks[p]:
            if guard(masks) != guard(theirs_guard.get(phi[t], [])):
                return ""
    return "exact"


# -- runners ---------------------------------------------------------------------------

_WORKER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dialects import parse_dialect
from common.ltlf.params import CompileLimits
print(json.dumps({"ready": True}), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    try:
        f = parse_dialect(req["text"], req["dialect"])
        limits = CompileLimits(**req["limits"])
        times = []
        while len(times) < req["repeat"]:
            t0 = time.process_time()
            dfa = compile_ltlf(f, limits=limits)
            times.append(time.process_time() - t0)
            if sum(times) > 0.2:
                break
        out = {"cpu_s": times, "states": dfa.n_states}
        n_cubes = (dfa.diagram.n_cubes() if dfa.diagram is not None
                   else sum(len(e.cubes) for o in dfa.edges for e in o))
        if req["want_dfa"]:
            out["dfa"] = {"atoms": list(dfa.atoms), "initial": dfa.initial,
                          "accepting": sorted(dfa.accepting)}
            if n_cubes <= 2_000_000 or dfa.diagram is None:
                out["dfa"]["edges"] = [[(e.target, e.cubes) for e in o] for o in dfa.edges]
            else:
                d = dfa.diagram
                out["dfa"]["diagram"] = {"var": list(d.var), "lo": list(d.lo),
                                         "hi": list(d.hi), "roots": list(d.roots)}
    except Exception as exc:
        out = {"error": type(exc).__name__, "detail": str(exc).splitlines()[0][:200]}
    print(json.dumps(out), flush=True)
"""


def _limits(memory_bytes: int, cpu_s: float | None) -> Callable[[], None]:
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
        if cpu_s is not None:
            cpu = math.ceil(cpu_s)
            resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))

    return apply


@dataclass
class OursWorker:
    """A Python process compiling formulas on request; restarted when it dies."""

    timeout_s: float
    memory_bytes: int
    proc: subprocess.Popen[str] | None = None
    restarts: int = 0

    def _start(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER, str(REPO)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            preexec_fn=_limits(self.memory_bytes, None),
        )
        if self._read(120.0) is None:
            raise RuntimeError("the compiler worker did not start")

    def _read(self, timeout_s: float) -> dict[str, Any] | None:
        assert self.proc is not None and self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        if not ready:
            return None
        line = self.proc.stdout.readline()
        if not line:
            return None
        data: dict[str, Any] = json.loads(line)
        return data

    def run(self, item: FormulaFile, repeat: int, want_dfa: bool) -> dict[str, Any]:
        if self.proc is None:
            self._start()
        assert self.proc is not None and self.proc.stdin is not None
        limits = {
            "max_seconds": self.timeout_s,
            "max_states": 10**9,
            "max_memory_mb": self.memory_bytes / 2**20,
        }
        req = {"text": item.text, "dialect": item.dialect, "limits": limits}
        self.proc.stdin.write(json.dumps({**req, "repeat": repeat, "want_dfa": want_dfa}) + "\n")
        self.proc.stdin.flush()
        reply = self._read(self.timeout_s * 2 + 30.0)
        if reply is None:
            self.close()
            self.restarts += 1
            return {"error": "died", "detail": "worker killed or silent (memory?)"}
        return reply

    def close(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stdout):
                if pipe is not None:
                    pipe.close()
            self.proc = None


def run_mona(program: str, timeout_s: float, memory_bytes: int, repeat: int) -> dict[str, Any]:
    """MONA's CPU times [s] (children's rusage) of compiling the program to its minimal
    automaton (``-n``: no analysis, nothing printed), the CPU time [s] of the run that
    also prints the automaton (``-w``, for the oracle), its output, or why it stopped.

    Ours is timed to a :class:`~common.ltlf.dfa.Dfa` whose guards stay a diagram until
    read, so MONA's compile-only time is the comparable one; printing every transition
    takes MONA longer than compiling for the automata with many edges."""
    mona = shutil.which("mona")
    if mona is None:
        return {"error": "not installed"}

    def once(flags: list[str], path: Path) -> tuple[float, subprocess.CompletedProcess[str]]:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run(
            [mona, *flags, str(path)],
            capture_output=True,
            text=True,
            timeout=timeout_s * 2 + 10.0,
            preexec_fn=_limits(memory_bytes, timeout_s),
            check=False,
        )
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), done

    times: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.mona"
        path.write_text(program, encoding="utf-8")
        try:
            while len(times) < repeat:
                cpu, done = once(["-q", "-u", "-n"], path)
                if done.returncode != 0:
                    why = "timeout" if cpu >= timeout_s else f"failed (exit {done.returncode})"
                    return {"error": why}
                times.append(cpu)
                if sum(times) > 0.2:
                    break
        except subprocess.TimeoutExpired:
            return {"error": "timeout"}
        try:
            printing_s, done = once(["-q", "-u", "-w"], path)
        except subprocess.TimeoutExpired:
            return {"cpu_s": times, "printing_s": None, "output": None}
    printed = done.returncode == 0 and "Automaton has" in done.stdout
    return {"cpu_s": times, "printing_s": printing_s, "output": done.stdout if printed else None}


# -- the run ---------------------------------------------------------------------------


@dataclass
class Row:
    family: str
    name: str
    ours_s: float | None = None
    ours_states: int | None = None
    ours_error: str = ""
    mona_s: float | None = None
    mona_states: int | None = None
    mona_error: str = ""
    oracle: str = ""  # "equal (exact)", "equal (sampled)", "DIFFERENT", "unchecked"
    extra: dict[str, Any] = field(default_factory=dict)


def _median(xs: list[float]) -> float:
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2


def _p95(xs: list[float]) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, math.ceil(0.95 * len(s)) - 1)]


def measure(item: FormulaFile, worker: OursWorker, timeout_s: float, memory_bytes: int) -> Row:
    row = Row(item.family, item.name)
    try:
        f = parse_dialect(item.text, item.dialect)
    except LtlfSyntaxError as exc:
        row.ours_error = row.mona_error = "syntax"
        row.extra["detail"] = str(exc).splitlines()[0]
        return row
    try:
        program: str | None = mona_program(f)
    except Exception as exc:  # the oracle's own translator failing is its limitation
        program = None
        row.mona_error = f"translation: {type(exc).__name__}"
    theirs: MonaDfa | None = None
    if program is not None:
        m = run_mona(program, timeout_s, memory_bytes, repeat=3)
        if "error" in m:
            row.mona_error = m["error"]
        else:
            row.mona_s = _median(m["cpu_s"])
            row.extra["mona_printing_s"] = m["printing_s"]
            if m["output"] is not None:
                theirs = parse_mona_output(m["output"])
                row.mona_states = theirs.n_states
    o = worker.run(item, repeat=3, want_dfa=theirs is not None)
    if "error" in o:
        row.ours_error = o["error"]
        row.extra["detail"] = o.get("detail", "")
    else:
        row.ours_s = _median(o["cpu_s"])
        row.ours_states = o["states"]
        if theirs is not None and "dfa" in o:
            same = same_language(o["dfa"], theirs, budget_s=120.0)
            if same is None:
                row.oracle = "unchecked"
            elif not same:
                row.oracle = "DIFFERENT"
            else:
                row.oracle = f"equal ({same})"
    return row


def family_summary(rows: list[Row], timeout_s: float) -> dict[str, Any]:
    ours = [r.ours_s if r.ours_s is not None else timeout_s for r in rows]
    mona = [r.mona_s if r.mona_s is not None else timeout_s for r in rows]
    last_ours = [r.name for r in rows if r.ours_s is not None]
    last_mona = [r.name for r in rows if r.mona_s is not None]
    return {
        "n": len(rows),
        "ours_ok": sum(r.ours_s is not None for r in rows),
        "mona_ok": sum(r.mona_s is not None for r in rows),
        "ours_median_s": _median(ours),
        "mona_median_s": _median(mona),
        "ours_p95_s": _p95(ours),
        "mona_p95_s": _p95(mona),
        "mona_printing_median_s": _median(
            [
                r.extra.get("mona_printing_s") or timeout_s if r.mona_s is not None else timeout_s
                for r in rows
            ]
        ),
        "mona_only": [r.name for r in rows if r.mona_s is not None and r.ours_s is None],
        "ours_only": sum(r.ours_s is not None and r.mona_s is None for r in rows),
        "equal": sum(r.oracle.startswith("equal") for r in rows),
        "sampled": sum(r.oracle == "equal (sampled)" for r in rows),
        "different": [r.name for r in rows if r.oracle == "DIFFERENT"],
        "unchecked": sum(r.oracle == "unchecked" for r in rows),
        "crashes": [r.name for r in rows if r.ours_error not in ("", "FormulaTooLarge")],
        "largest_ours": max(last_ours) if last_ours else "-",
        "largest_mona": max(last_mona) if last_mona else "-",
    }


def _ms(x: float) -> str:
    return f"{x * 1e3:.1f}" if x < 10 else f"{x * 1e3:.0f}"


def render(summaries: dict[str, dict[str, Any]], timeout_s: float) -> str:
    head = (
        f"{'family':<34} {'n':>4} {'ours ok':>7} {'MONA ok':>7} "
        f"{'median ms ours/MONA':>20} {'ratio':>6} {'p95 ms ours/MONA':>18} {'ratio':>6} "
        f"{'oracle =':>8}  largest ours / MONA"
    )
    lines = [
        f"CPU time per formula (failures count as the {timeout_s:g} s limit); ratio = ours / MONA",
        "",
        head,
    ]
    for fam, s in summaries.items():
        med = f"{_ms(s['ours_median_s'])}/{_ms(s['mona_median_s'])}"
        p95 = f"{_ms(s['ours_p95_s'])}/{_ms(s['mona_p95_s'])}"
        lines.append(
            f"{fam:<34} {s['n']:>4} {s['ours_ok']:>7} {s['mona_ok']:>7} {med:>20} "
            f"{s['ours_median_s'] / s['mona_median_s']:>6.2f} {p95:>18} "
            f"{s['ours_p95_s'] / s['mona_p95_s']:>6.2f} {s['equal']:>8}  "
            f"{s['largest_ours']} / {s['largest_mona']}"
        )
    notes = []
    for fam, s in summaries.items():
        if s["mona_only"]:
            notes.append(f"{fam}: MONA finishes, ours does not: {', '.join(s['mona_only'])}")
        if s["different"]:
            notes.append(f"{fam}: ORACLE DISAGREES on {', '.join(s['different'])}")
        if s["crashes"]:
            notes.append(f"{fam}: compiler errors other than a refusal: {s['crashes']}")
        if s["sampled"]:
            notes.append(
                f"{fam}: {s['sampled']} of the equal languages checked on random symbols"
                f" ({SAMPLED_SYMBOLS} per state), the others exactly"
            )
        if s["unchecked"]:
            notes.append(f"{fam}: {s['unchecked']} language checks over their time budget")
    return "\n".join(lines + (["", *notes] if notes else []))


def iter_rows(
    items: list[FormulaFile], timeout_s: float, memory_bytes: int, progress: bool
) -> Iterator[Row]:
    worker = OursWorker(timeout_s, memory_bytes)
    try:
        for item in items:
            row = measure(item, worker, timeout_s, memory_bytes)
            if progress:
                print(
                    f"  {row.family}/{row.name}: ours {row.ours_s or row.ours_error} "
                    f"({row.ours_states}) MONA {row.mona_s or row.mona_error} "
                    f"({row.mona_states}) {row.oracle}",
                    file=sys.stderr,
                    flush=True,
                )
            yield row
    finally:
        worker.close()


def run(
    root: Path,
    syntax: str,
    timeout_s: float,
    memory_gb: float,
    every: int,
    progress: bool,
) -> dict[str, Any]:
    items = discover(root, syntax)[::every]
    memory_bytes = int(memory_gb * 2**30)
    t0 = time.perf_counter()
    rows = list(iter_rows(items, timeout_s, memory_bytes, progress))
    families: dict[str, list[Row]] = {}
    for r in rows:
        families.setdefault(r.family, []).append(r)
    summaries = {fam: family_summary(rs, timeout_s) for fam, rs in families.items()}
    return {
        "root": str(root),
        "timeout_s": timeout_s,
        "memory_gb": memory_gb,
        "every": every,
        "cpus": os.cpu_count(),
        "summaries": summaries,
        "rows": [r.__dict__ for r in rows],
        "wall_s": time.perf_counter() - t0,
    }
