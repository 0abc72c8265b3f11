"""``coexplore bench plan --quick``: runs, writes its JSON, and 2-opt never loses."""

from __future__ import annotations

import json
from pathlib import Path

from bench.cli import main


def test_bench_plan_quick_writes_its_figures(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    assert main(["plan", "--quick", "--json", str(out)]) == 0
    figures = json.loads(out.read_text(encoding="utf-8"))
    assert set(figures["sizes"]) == {"8", "20"}
    for size in figures["sizes"].values():
        assert size["median_gain"] >= 0.0 and size["best_gain"] >= size["median_gain"]
        assert 0.0 <= size["changed_share"] <= 1.0
        assert size["two_opt_us"] > 0
