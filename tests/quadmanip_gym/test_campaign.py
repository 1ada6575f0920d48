"""Campaigns: jobs in processes give the results of jobs in order; the gait feasibility grid on one cell."""

import math

import pytest

from quadmanip_gym.experiments.gaits import CONDITIONS, feasibility_summary, gait_feasibility, grid
from quadmanip_gym.experiments.jobs import run_jobs


def test_jobs_in_processes_equal_jobs_in_order():
    seen = []
    assert run_jobs(math.sqrt, [1.0, 4.0, 9.0], n_jobs=2, progress=seen.append) == [1.0, 2.0, 3.0]
    assert run_jobs(math.sqrt, [1.0, 4.0, 9.0]) == [1.0, 2.0, 3.0] and seen == [1, 1, 1]
    with pytest.raises(ValueError, match="n_jobs"):
        run_jobs(math.sqrt, [1.0], n_jobs=0)


def test_grid_values():
    assert grid("0.5:0.6:0.05").tolist() == [0.5, 0.55, 0.6]
    assert grid("1.4,1.8").tolist() == [1.4, 1.8]
    with pytest.raises(ValueError, match="start <= stop"):
        grid("1:0:0.1")


def test_one_gait_cell_in_place_with_a_push(robot, controller_params):
    """GP2 with a 50 N push is walkable within the speed limits: its demand and its limited run are recorded."""
    doc = gait_feasibility(robot, controller_params, [0.65], [1.4], conditions=[CONDITIONS[1]], duration=1.5)
    (row,) = doc["runs"]
    assert row["unlimited"]["peak_leg_speed_ratio"] < 1.0  # a slow gait asks the legs for less than 12 rad/s
    limited = row["limited"]
    assert not limited["fell"] and limited["qp_failures"] == 0 and limited["velocity_limit_hits"] == 0
    assert limited["energy_J"] > 0 and limited["ee_error_mm"] > 0
    assert row["feasible"] and doc["feasible"] == [{"duty_factor": 0.65, "step_frequency": 1.4}]
    assert "**F**" in feasibility_summary(doc)
