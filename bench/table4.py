"""``coexplore bench table4``: value sensitivity (paper Table IV): the mission, semantic and
geometric value groups swept over 0-1 with the others at the tuned point, on the nested
sequential mission. See :mod:`bench.table1`."""

from __future__ import annotations

from collections.abc import Sequence

from bench.table1 import main_for, table4_kind


def main(argv: Sequence[str]) -> int:
    return main_for(table4_kind(), argv)
