"""Whole episodes in one process (the services of compose.yaml over InMemoryBus): the
mission ends with the verdict the ground truth calls for."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.episode import run_in_process
from common.world.load import load_house

pytestmark = pytest.mark.slow


def test_generated_house_with_a_fridge_is_accomplished() -> None:
    assert any(o.category == "fridge" for o in load_house("generated", 4).objects)
    result = run_in_process(seed=4, house="generated")
    assert result.summary is not None and result.summary.outcome == "accepted"


def test_mission_on_an_absent_object_ends_infeasible(tmp_path: Path) -> None:
    mission = tmp_path / "bed.yaml"
    mission.write_text("name: find bed\nformula: F bed\natoms:\n  bed: {object: bed}\n")
    assert not any(o.category == "bed" for o in load_house("two_room").objects)
    result = run_in_process(seed=0, mission=str(mission))
    assert result.summary is not None
    assert result.summary.outcome == "infeasible"
    assert result.summary.coverage > 0.8


def test_the_papers_strategy_accomplishes_the_mission() -> None:
    result = run_in_process(seed=4, house="generated", strategy="coexplore")
    assert result.summary is not None and result.summary.outcome == "accepted"


def test_a_robot_squeezed_between_sofa_and_table_gets_out_and_finds_the_fridge() -> None:
    """Seed 2 of the two-room house: at 31 s the robot stands in the 0.4 m gap between
    the sofa and the coffee table, heading off its path; a base that only arcs forward
    touched the table for ever and the mission ended INFEASIBLE at 98 s."""
    result = run_in_process(seed=2)
    assert result.summary is not None
    assert result.summary.outcome == "accepted" and result.summary.gt_satisfied
    assert result.summary.stuck_s < 15.0


def test_verified_mission_on_absent_objects_ends_infeasible(tmp_path: Path) -> None:
    """Six kitchen categories the two-room house does not hold, under the stub's default
    error model (which does hallucinate them, from the kitchen's prior): the robot that
    doubts what it sees explores, retires what it does not see again, and reports
    INFEASIBLE, never ACCEPTED."""
    mission = tmp_path / "absent.yaml"
    mission.write_text(
        "name: absent kitchen objects\n"
        "formula: F (toaster | microwave | stool | chair | coffee | shelf)\n"
        "atoms:\n  toaster: {object: toaster}\n  microwave: {object: microwave}\n"
        "  stool: {object: stool}\n  chair: {object: chair}\n"
        "  coffee: {object: coffee machine}\n  shelf: {object: shelving unit}\n"
    )
    present = {o.category for o in load_house("two_room").objects}
    assert not present & {"toaster", "microwave", "stool", "chair", "coffee machine"}
    result = run_in_process(
        seed=0, mission=str(mission), strategy="coexplore_verified", max_sim_time_s=300
    )
    assert result.summary is not None
    assert result.summary.outcome == "infeasible"
    assert "false_accept" not in result.summary.causes
