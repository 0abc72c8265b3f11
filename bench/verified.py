"""``coexplore bench verified``: ``coexplore_verified`` (an existence belief per object,
verify before credit, belief-valued plans; ``services/planner/strategies/verified.py``)
against the paper's ``coexplore`` on the same episodes, with one row per mechanism turned
off (``coexplore_verified@verification.NAME=false``), the negative set included. See
:mod:`bench.table1`."""

from __future__ import annotations

from collections.abc import Sequence

from bench.table1 import main_for, verified_kind


def main(argv: Sequence[str]) -> int:
    return main_for(verified_kind(), argv)
