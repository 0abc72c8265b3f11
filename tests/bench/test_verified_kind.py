"""``coexplore bench verified``: its rows are runnable methods, each turning one mechanism off."""

from __future__ import annotations

import os
from unittest import mock

from bench.benchmark import parse_method
from bench.table1 import VERIFIED_MECHANISMS, table1_kind, verified_kind
from common.settings import Settings
from services.planner.node import STRATEGIES


def test_every_row_is_a_strategy_and_turns_off_one_mechanism() -> None:
    kind = verified_kind()
    assert kind.negative and "coexplore" in kind.methods
    rows = [parse_method(m) for m in kind.methods]
    assert all(r.strategy in STRATEGIES for r in rows)
    ablations = [r for r in rows if r.env]
    assert len(ablations) == len(VERIFIED_MECHANISMS)
    for row, mechanism in zip(ablations, VERIFIED_MECHANISMS, strict=True):
        env = {**dict(row.env), "COEXPLORE_STRATEGY": row.strategy}
        with mock.patch.dict(os.environ, env):
            settings = Settings()
        assert settings.verified
        assert getattr(settings.verification, mechanism) is False
        others = [m for m in VERIFIED_MECHANISMS if m != mechanism]
        assert all(getattr(settings.verification, m) for m in others)
    assert "coexplore_verified" in table1_kind().methods


def test_episodes_of_two_generated_houses_have_their_own_names() -> None:
    from bench.benchmark import EpisodeSpec

    def spec(seed: str) -> EpisodeSpec:
        return EpisodeSpec(
            method="coexplore",
            strategy="coexplore",
            family="search",
            mission="missions/family_search.yaml",
            house="generated",
            placeholders=(("a", "fridge"),),
            start=(0.0, 0.0, 0.0),
            seed=1,
            env=(("COEXPLORE_WORLD__HOUSE_SEED", seed),),
        )

    assert spec("1").key != spec("2").key  # (their pictures would overwrite each other)
    assert "generated_2" in spec("2").key
