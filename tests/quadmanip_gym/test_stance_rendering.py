"""Closed loop in MuJoCo: a 50 N step in stance is rendered within the issue's bounds (CI-sized runs)."""

import pytest

from quadmanip_gym.experiments.runs import run_metrics, simulate


@pytest.mark.parametrize("run_id", ["fig2-nominal", "fig5-low"])
def test_step_is_rendered(robot, controller_params, paper_config, run_id):
    run = paper_config.runs[run_id].model_copy(update={"duration": 3.5})
    table, loop, timings = simulate(robot, controller_params, run, paper_config.settle)
    result = run_metrics(run_id, run, table, loop, timings)
    m, e = result.metrics, result.events
    assert not e["fell"] and e["qp_failures"] == 0
    assert m["ee"]["x"]["nrmse"] <= 0.03
    assert m["base"]["x"]["nrmse"] <= 0.05
    assert abs(m["steady_state"]["base"]["x"]["rel_error"]) <= 0.03  # x_b -> F / K_b
    assert abs(m["steady_state"]["ee"]["x"]["rel_error"]) <= 0.03  # x_e -> F / K_b + F / K_e
    assert m["stance_slip_mm"] < 5.0
    # Off the force axis the base stays within a millimetre; the EE within 1 cm (the 0.4 kg EE
    # saturates the arm's torques for a few ticks after the step and dips 5 mm in z).
    assert m["base"]["y"]["peak_error"] < 1e-3 and m["ee"]["z"]["peak_error"] < 1e-2
