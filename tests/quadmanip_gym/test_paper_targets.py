"""The issue's acceptance targets on the full-length paper runs (slow: run with `pytest -m slow`)."""

import pytest

from quadmanip_gym.experiments import run_experiments

pytestmark = pytest.mark.slow


def test_stance_targets(robot, controller_params, paper_config):
    ids = ["fig2-nominal", "fig2-high", "fig5-low", "fig5-nominal", "fig5-high"]
    for r in run_experiments(robot, controller_params, paper_config, ids):
        m, e = r.metrics, r.events
        assert not e["fell"] and e["qp_failures"] == 0, r.run_id
        assert e["velocity_limit_hits"] == 0, r.run_id  # no joint over its hardware speed limit
        assert m["stance_slip_mm"] < 5.0, r.run_id
        if r.run.figure == "fig5":
            assert m["ee"]["x"]["nrmse"] <= 0.03, r.run_id
        if r.run_id in ("fig2-nominal", "fig2-high"):
            assert m["base"]["x"]["nrmse"] <= 0.05, r.run_id
        for part in ("base", "ee"):
            assert abs(m["steady_state"][part]["x"]["rel_error"]) <= 0.03, (r.run_id, part)


def test_trot_targets(robot, controller_params, paper_config):
    for r in run_experiments(robot, controller_params, paper_config, ["fig6-gp1", "fig6-gp2", "fig6-gp3", "fig6-gp4"]):
        assert not r.events["fell"] and r.events["qp_failures"] == 0, r.run_id
        assert r.events["velocity_limit_hits"] == 0, r.run_id
        assert r.table[-1, 0] - r.run.force.onset >= 10.0 - 2e-3, r.run_id  # 10 s of trot after the step
        assert r.metrics["ee"]["x"]["nrmse"] <= 0.15, r.run_id
