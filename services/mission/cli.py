"""``coexplore mission check FILE`` / ``coexplore mission show FILE --png OUT``.

``check`` parses and compiles a mission file and prints the automaton with the analysis
the planner uses (paper eqs. 7-8): per state r and b, on the literal automaton and with
one object at a time, the verdict, the outgoing atoms, blocking states and cycles. A bad
file exits with status 1 and the positioned message. ``show`` draws the automaton with
each state annotated with r and b. A family file checks without ``--placeholders``: its
placeholders then stand for themselves.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from collections import deque
from pathlib import Path

from common.ltlf.analysis import DfaAnalysis, analyse, cyclic_components, verdict
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import Dfa, guard_text
from common.ltlf.mission_file import (
    MissionFileError,
    atom_dwell_s,
    declared_placeholders,
    load_mission,
    one_object_symbols,
    parse_placeholders,
)
from common.ltlf.params import MissionParams
from common.msgs import MissionSpec


def _load(path: str, placeholders: str, *, concrete: bool = False) -> MissionSpec:
    """The mission of ``path``; a family file without ``placeholders`` is checked with its
    placeholders standing for themselves (said on stderr), or refused when ``concrete``
    (a mission to run)."""
    given = parse_placeholders(placeholders)
    declared = declared_placeholders(path)
    if declared and not given:
        names = ", ".join(declared)
        example = ",".join(f"{p}=CATEGORY" for p in declared)
        if concrete:
            raise ValueError(
                f"{path} is a mission family (placeholders {names}): give --placeholders {example}"
            )
        print(
            f"coexplore mission: note: {path} is a mission family; its placeholders "
            f"({names}) stand for themselves here; --placeholders {example} checks one "
            "mission of it",
            file=sys.stderr,
        )
        given = {p: p for p in declared}
    return load_mission(path, given)


def known_categories() -> frozenset[str]:
    """The object categories the houses and the label matcher know (ProcTHOR's object
    types and the synonyms' targets)."""
    from common.scene.labels import NEAR_CATEGORIES, SYNONYMS
    from common.world.house import category_words
    from common.world.procthor import asset_sizes

    known = {category_words(t) for t, _ in asset_sizes().values()}
    known |= set(SYNONYMS.values()) | set(NEAR_CATEGORIES)
    for near in NEAR_CATEGORIES.values():
        known |= set(near)
    return frozenset(known)


def unknown_category_warnings(spec: MissionSpec, skip: frozenset[str] = frozenset()) -> list[str]:
    """One line per atom whose category no house or detector names, with the nearest
    known ones (a typo, or an open-vocabulary category on purpose); categories in
    ``skip`` (unfilled placeholders) pass."""
    import difflib

    from common.scene.labels import SYNONYMS, normalize

    known = known_categories()
    lines = []
    for atom, a in spec.atoms.items():
        category = normalize(a.object)
        if category in known or category in SYNONYMS or a.object in skip:
            continue
        near = difflib.get_close_matches(category, sorted(known), n=3, cutoff=0.6)
        hint = f"; nearest known: {', '.join(near)}" if near else ""
        lines.append(
            f"warning: atom {atom!r}: category {a.object!r} is not one the houses or the "
            f"detector know (the VLM may still name it){hint}"
        )
    return lines


def _fmt(x: float) -> str:
    return "inf" if x == math.inf else str(int(x))


def _analyses(spec: MissionSpec, dfa: Dfa) -> tuple[DfaAnalysis, DfaAnalysis]:
    dwell = atom_dwell_s(spec, MissionParams().tau_visit_s)
    return analyse(dfa), analyse(dfa, symbols=one_object_symbols(spec, dwell))


def report(spec: MissionSpec, dfa: Dfa) -> str:
    """The text ``check`` prints."""
    dwell = atom_dwell_s(spec, MissionParams().tau_visit_s)
    literal, single = _analyses(spec, dfa)
    lines = [f"mission: {spec.name}"]
    if spec.description:
        lines.append(f"description: {' '.join(spec.description.split())}")
    lines.append(f"formula: {spec.formula}")
    lines.append("atoms:")
    for atom, a in spec.atoms.items():
        lines.append(f"  {atom:<14} {a.object!r}, dwell {dwell[atom]:g} s")
    acc = ", ".join(str(q) for q in sorted(dfa.accepting)) or "none"
    lines.append(f"automaton: {dfa.n_states} states, initial {dfa.initial}, accepting {acc}")
    if literal.cyclic:
        comps = "; ".join("{" + ", ".join(map(str, sorted(c))) + "}" for c in literal.cyclic)
        lines.append(
            f"cycles beyond self-loops: {comps} (the paper assumes acyclic automata; "
            "b counts each cycle as one node)"
        )
    else:
        lines.append("acyclic up to self-loops")
    blocking = ", ".join(str(q) for q in sorted(literal.blocking)) or "none"
    lines.append(f"blocking states: {blocking}")
    lines.append("")
    lines.append("state acc    r    b |   r1   b1 | verdict              outgoing atoms")
    lines.append("          any symbol | one object at a time")
    for q in dfa.states:
        lines.append(
            f"{q:>5} {'*' if q in dfa.accepting else ' ':>3} "
            f"{_fmt(literal.r[q]):>4} {literal.b[q]:>4} | "
            f"{_fmt(single.r[q]):>4} {single.b[q]:>4} | "
            f"{verdict(dfa, q):<20} {', '.join(sorted(literal.outgoing[q])) or '-'}"
        )
    lines.append("")
    lines.append("transitions:")
    for q, out in enumerate(dfa.edges):
        for e in out:
            lines.append(f"  {q} -> {e.target}: {guard_text(e.cubes, dfa.atoms)}")
    return "\n".join(lines)


def _layers(dfa: Dfa, blocking: frozenset[int]) -> dict[int, int]:
    """Column of each state: the longest path from q0 ignoring self-loops (breadth-first
    depth where there are cycles); blocking states go one column past the last."""
    depth = {dfa.initial: 0}
    queue = deque([dfa.initial])
    while queue:
        q = queue.popleft()
        for t in dfa.successors(q):
            if t not in depth:
                depth[t] = depth[q] + 1
                queue.append(t)
    if not cyclic_components(dfa):
        for _ in range(dfa.n_states):  # Bellman-Ford style relaxation on the DAG
            changed = False
            for q in depth:
                for t in dfa.successors(q):
                    if t != q and depth[t] < depth[q] + 1:
                        depth[t] = depth[q] + 1
                        changed = True
            if not changed:
                break
    live = [d for q, d in depth.items() if q not in blocking]
    last = max(live) if live else 0
    for q in dfa.states:
        if q in blocking or q not in depth:
            depth[q] = last + 1 if q != dfa.initial else 0
    return depth


def draw(spec: MissionSpec, dfa: Dfa, png: Path) -> None:
    """Draw the automaton to ``png``: states by breadth-first layer, r and b under each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyArrowPatch

    literal, single = _analyses(spec, dfa)
    depth = _layers(dfa, literal.blocking)
    by_layer: dict[int, list[int]] = {}
    for q in dfa.states:
        by_layer.setdefault(depth[q], []).append(q)
    dx_m, dy_m = 3.6, 3.0
    pos: dict[int, tuple[float, float]] = {}
    for layer, qs in by_layer.items():
        live = [q for q in qs if q not in literal.blocking]
        for i, q in enumerate(live):
            pos[q] = (dx_m * layer, dy_m * (i - (len(live) - 1) / 2))
    # Blocking states (the rejecting sink) below the middle, out of the way.
    low_y = min((p[1] for p in pos.values()), default=0.0) - dy_m
    mid_x = dx_m * (max(depth[q] for q in pos) if pos else 0) / 2
    dead = sorted(literal.blocking)
    for i, q in enumerate(dead):
        pos[q] = (mid_x + dx_m * (i - (len(dead) - 1) / 2), low_y)
    width = dx_m * (max(by_layer) + 1) + 2
    height = dy_m * max(len(v) for v in by_layer.values()) + 2
    fig, ax = plt.subplots(figsize=(max(6.0, width * 1.3), max(4.0, height * 1.2)))
    radius = 0.45
    for q, (x, y) in pos.items():
        ax.add_patch(Circle((x, y), radius, fill=False, lw=1.5))
        if q in dfa.accepting:
            ax.add_patch(Circle((x, y), radius * 0.82, fill=False, lw=1.2))
        ax.text(x, y, str(q), ha="center", va="center", fontsize=12, weight="bold")
        ax.text(
            x,
            y - radius - 0.25,
            f"r={_fmt(literal.r[q])} b={literal.b[q]}\nr1={_fmt(single.r[q])} b1={single.b[q]}",
            ha="center",
            va="top",
            fontsize=8,
            color="tab:blue",
        )
    x0, y0 = pos[dfa.initial]
    ax.annotate(
        "",
        xy=(x0 - radius, y0),
        xytext=(x0 - radius - 0.8, y0),
        arrowprops={"arrowstyle": "->", "lw": 1.5},
    )
    for q, out in enumerate(dfa.edges):
        for e in out:
            label = guard_text(e.cubes, dfa.atoms)
            if len(label) > 48:
                label = label[:45] + "..."
            (x1, y1), (x2, y2) = pos[q], pos[e.target]
            if e.target == q:
                ax.add_patch(
                    FancyArrowPatch(
                        (x1 - 0.2, y1 + radius),
                        (x1 + 0.2, y1 + radius),
                        connectionstyle="arc3,rad=-2.2",
                        arrowstyle="->",
                        mutation_scale=12,
                    )
                )
                ax.text(x1, y1 + radius + 0.55, label, ha="center", fontsize=7)
                continue
            skip = abs(depth[e.target] - depth[q]) > 1 and e.target not in literal.blocking
            rad = 0.3 if skip else 0.12
            arrow = FancyArrowPatch(
                (x1, y1),
                (x2, y2),
                connectionstyle=f"arc3,rad={rad}",
                arrowstyle="->",
                mutation_scale=12,
                shrinkA=radius * 72 / 2.2,
                shrinkB=radius * 72 / 2.2,
                color="dimgray",
            )
            ax.add_patch(arrow)
            # The midpoint of matplotlib's arc3 Bezier curve.
            lx = (x1 + x2) / 2 + 0.5 * rad * (y2 - y1)
            ly = (y1 + y2) / 2 - 0.5 * rad * (x2 - x1)
            ax.text(
                lx,
                ly,
                label,
                ha="center",
                va="center",
                fontsize=7,
                color="black",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
            )
    ax.set_title(f"{spec.name}: {spec.formula}", fontsize=10)
    ax.set_aspect("equal")
    ax.autoscale_view()
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 2.0, max(xs) + 2.0)
    ax.set_ylim(min(ys) - 1.8, max(ys) + 1.8)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


async def _send(spec: MissionSpec, connect: str, robot: str) -> int:
    """Ask the running mission service to switch to ``spec``; print its answer."""
    from common import codec, keys
    from common.bus.base import BusError
    from common.bus.zenoh_bus import open_bus
    from common.msgs import Ack, SetMissionRequest
    from common.settings import BusParams

    try:
        bus = await open_bus(BusParams(connect=(connect,), connect_timeout_s=3.0))
    except BusError as exc:
        print(f"coexplore mission set: {exc}", file=sys.stderr)
        return 3
    try:
        reply = await bus.request(
            keys.mission_set(robot), codec.encode(SetMissionRequest(spec=spec)), timeout_s=5.0
        )
        ack = codec.decode(reply, Ack)
    except (BusError, codec.DecodeError) as exc:
        print(f"coexplore mission set: no answer from the mission service: {exc}", file=sys.stderr)
        return 3
    finally:
        await bus.close()
    print(("accepted: " if ack.ok else "refused: ") + ack.detail)
    return 0 if ack.ok else 1


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore mission", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="parse, compile and analyse a mission file")
    show = sub.add_parser("show", help="draw the automaton of a mission file")
    for p in (check, show):
        p.add_argument("file", help="mission file (YAML)")
        p.add_argument("--placeholders", default="", help="e.g. a=fridge,b=bed")
    show.add_argument("--png", required=True, type=Path, help="output image")
    send = sub.add_parser(
        "set", help="load a mission file into a running mission service (mission/set)"
    )
    send.add_argument("file", help="mission file (YAML)")
    send.add_argument("--placeholders", default="", help="e.g. a=fridge,b=bed")
    send.add_argument(
        "--connect", default="tcp/127.0.0.1:7447", help="zenoh router of the running robot"
    )
    send.add_argument("--robot", default="robot1", help="robot id")
    args = parser.parse_args(argv)
    try:
        spec = _load(args.file, args.placeholders, concrete=args.command == "set")
        dfa = compile_ltlf(spec.formula, tuple(spec.atoms))
    except MissionFileError as exc:
        print(f"coexplore mission: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:  # --placeholders syntax, a family to run, a formula too large
        print(f"coexplore mission: {exc}", file=sys.stderr)
        return 2
    unfilled = frozenset() if args.placeholders else frozenset(declared_placeholders(args.file))
    for line in unknown_category_warnings(spec, unfilled):
        print(f"coexplore mission: {line}", file=sys.stderr)
    if args.command == "check":
        print(report(spec, dfa))
        return 0
    if args.command == "set":
        return asyncio.run(_send(spec, args.connect, args.robot))
    draw(spec, dfa, args.png)
    print(f"wrote {args.png} ({dfa.n_states} states)")
    return 0
