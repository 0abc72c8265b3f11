"""``coexplore bench table2``: the ablation of the semantic hints (paper Table II): Ours
against No hints (no semantic waypoints; the VLM still detects). See :mod:`bench.table1`."""

from __future__ import annotations

from collections.abc import Sequence

from bench.table1 import main_for, table2_kind


def main(argv: Sequence[str]) -> int:
    return main_for(table2_kind(), argv)
