"""Force profiles and rendering metrics."""

import numpy as np
import pytest
from pydantic import ValidationError

from controllers.params import ImpedanceParams
from controllers.template import ImpedanceTemplate, template_state_matrices
from quadmanip_gym import metrics
from quadmanip_gym.sim.pushes import ChirpForce, StepForce


def test_step_profile():
    step = StepForce(magnitude=50, direction=(0, 2, 0), onset=0.2)
    np.testing.assert_allclose(step.force(0.1), 0.0)
    np.testing.assert_allclose(step.force(0.2), [0, 50, 0])


def test_chirp_profile_frequency_sweeps():
    chirp = ChirpForce(amplitude=10, axis="y", f0=1, f1=3, duration=2, onset=0.5)
    t = np.arange(0.5, 2.5, 1e-4)
    y = np.array([chirp.force(ti)[1] for ti in t])
    assert np.abs(y).max() == pytest.approx(10, rel=1e-3)
    crossings = np.flatnonzero(np.diff(np.sign(y)) != 0)
    # Mean frequency (1 + 3) / 2 over 2 s: 4 cycles, 8 zero crossings.
    assert len(crossings) == pytest.approx(8, abs=1)
    assert np.all(chirp.force(3.0) == 0)


@pytest.mark.parametrize("bad", [{"magnitude": -1}, {"magnitude": 50, "direction": (0, 0, 0)}, {"magnitude": float("nan")}])
def test_bad_profiles_rejected(bad):
    with pytest.raises(ValidationError):
        StepForce(**bad)


def test_axis_errors_on_known_signals():
    ref = np.zeros((100, 3))
    ref[:, 0] = np.linspace(0, 0.05, 100)
    act = ref.copy()
    act[:, 0] += 0.001
    out = metrics.axis_errors(act, ref)
    assert out["x"]["rmse"] == pytest.approx(0.001)
    assert out["x"]["nrmse"] == pytest.approx(0.02)
    assert out["x"]["peak_error"] == pytest.approx(0.001)
    assert np.isnan(out["y"]["nrmse"])  # no reference motion: NRMSE undefined, not zero


def test_frequency_response_recovers_the_template():
    """Drive the exact template with a chirp: the estimate matches the analytic compliance."""
    params = ImpedanceParams.critically_damped(92, 1000, 4, 500)
    template = ImpedanceTemplate(params, 1e-3)
    chirp = ChirpForce(amplitude=30, axis="x", f0=0, f1=5, duration=10, onset=0.0)
    t = np.arange(0, 11, 1e-3)
    force, base = np.zeros(len(t)), np.zeros(len(t))
    for k, tk in enumerate(t):
        base[k] = template.base_displacement[0]
        force[k] = chirp.force(tk)[0]
        template.step(chirp.force(tk))
    f, h = metrics.frequency_response(t, force, base, 0.5, 4.0)
    a, b = template_state_matrices(params)
    ref = metrics.template_response(a[0], b[0], 0, f)
    np.testing.assert_allclose(np.abs(h), np.abs(ref), rtol=0.1)


def test_rendering_errors_per_axis_and_in_3d_against_a_hand_computed_case():
    from quadmanip_gym.metrics import rendering_errors

    reference = np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.04], [0.06, 0.0, 0.08]])  # peak |ref| = 0.1 m
    actual = reference + np.array([[0.0, 0.0, 0.0], [0.0, 0.003, 0.004], [0.0, -0.003, 0.004]])
    e = rendering_errors(actual, reference)
    assert e["x"]["rmse"] == 0.0 and e["x"]["peak_error"] == 0.0
    assert e["y"]["rmse"] == pytest.approx(np.sqrt(2 * 0.003**2 / 3)) and e["y"]["peak_error"] == pytest.approx(0.003)
    assert e["3d"]["peak_error"] == pytest.approx(0.005)  # |(0, 0.003, 0.004)|
    assert e["3d"]["rmse"] == pytest.approx(np.sqrt(2 * 0.005**2 / 3))
    assert e["3d"]["nrmse"] == pytest.approx(e["3d"]["rmse"] / 0.1)  # one scale: the peak displacement magnitude
    assert e["y"]["nrmse"] == pytest.approx(e["y"]["rmse"] / 0.1)  # an axis with no reference motion is still judged
    assert np.isnan(rendering_errors(actual, np.zeros_like(actual))["3d"]["nrmse"])  # no motion asked: undefined
