"""The trot: contact schedule, swing trajectories and parameter checks."""

import numpy as np
import pytest
from pydantic import ValidationError

from controllers.gait import GaitParams, TrotGait, push_lean, scheduled_phase, scheduled_stance, swing_reference
from controllers.ground import GroundEstimate
from controllers.params import FootPlacement


def test_schedule_diagonal_pairs_and_four_stance_windows():
    params = GaitParams(duty_factor=0.65, step_frequency=1.4)
    samples_per_cycle = 10_000
    t = np.arange(2 * samples_per_cycle) / (1.4 * samples_per_cycle)  # two cycles
    stance = np.array([scheduled_stance(ti, params) for ti in t])  # legs lf, lh, rf, rh
    np.testing.assert_array_equal(stance[:, 0], stance[:, 3])  # LF and RH together
    np.testing.assert_array_equal(stance[:, 1], stance[:, 2])  # RF and LH together
    half = samples_per_cycle // 2  # the other pair runs the same schedule half a cycle later
    assert np.sum(stance[half:, 1] != stance[:-half, 0]) <= 4  # up to rounding at the switching instants
    assert np.any(stance[:, 0] != stance[:, 1])  # ... and so is not the same schedule
    assert np.mean(stance[:, 0]) == pytest.approx(0.65, abs=1e-3)  # duty factor
    four = np.all(stance, axis=1)
    assert np.mean(four) == pytest.approx(2 * (0.65 - 0.5), abs=1e-3)  # two windows of (df - 0.5)/fs per cycle
    assert not np.any(~stance[:, 0] & ~stance[:, 1])  # never fewer than two feet down


def test_swing_lasts_one_minus_df_over_fs():
    params = GaitParams(duty_factor=0.55, step_frequency=1.8)
    assert params.swing_duration == pytest.approx(0.45 / 1.8)
    t = np.arange(0, 1 / 1.8, 1e-5)
    phase = np.array([scheduled_phase(ti, 1.8)[0] for ti in t])
    assert np.mean(phase >= 0.55) * (1 / 1.8) == pytest.approx(params.swing_duration, rel=1e-3)


def test_swing_trajectory_endpoints_and_continuity():
    start, end = np.array([0.3, 0.2, 0.0]), np.array([0.35, 0.18, 0.0])
    duration, height = 0.25, 0.08
    p0, v0, a0 = swing_reference(start, end, height, 0.0, duration)
    p1, v1, a1 = swing_reference(start, end, height, 1.0, duration)
    np.testing.assert_allclose(p0, start)
    np.testing.assert_allclose(p1, end)
    for x in (v0, a0, v1, a1):
        np.testing.assert_allclose(x, 0.0, atol=1e-9)  # lifts off and lands at rest
    pm, _, _ = swing_reference(start, end, height, 0.5, duration)
    assert pm[2] == pytest.approx(height)
    # Velocity and acceleration are the time derivatives of position (finite differences).
    ds = 1e-6
    for s in (0.1, 0.37, 0.8):
        pa, va, aa = swing_reference(start, end, height, s, duration)
        pb, vb, _ = swing_reference(start, end, height, s + ds, duration)
        np.testing.assert_allclose((pb - pa) / (ds * duration), va, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose((vb - va) / (ds * duration), aa, rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize(
    "kwargs, field, bound",
    [
        ({"duty_factor": 0.45, "step_frequency": 1.4}, "duty_factor", "greater than or equal to 0.5"),
        ({"duty_factor": 0.95, "step_frequency": 1.4}, "duty_factor", "less than 0.95"),
        ({"duty_factor": 0.6, "step_frequency": 0.0}, "step_frequency", "greater than 0.2"),
        ({"duty_factor": float("nan"), "step_frequency": 1.4}, "duty_factor", "finite"),
    ],
)
def test_invalid_gait_parameters(kwargs, field, bound):
    with pytest.raises(ValidationError) as err:
        GaitParams(**kwargs)
    text = str(err.value)
    assert field in text and bound in text


def test_push_lean_balances_the_moment():
    lean = push_lean(np.array([50.0, 0.0, 0.0]), push_height=1.0, weight=931.0)
    assert lean[0] * 931.0 == pytest.approx(50.0 * 1.0)  # m g d = F h
    assert lean[2] == 0.0


class _StandingDynamics:
    """What TrotGait reads of the robot: feet at the nominal stance, base level at the origin, at rest."""

    def __init__(self, feet):
        self.feet, self.base_rotation, self.com = feet, np.eye(3), np.zeros(3)
        self.foot_jac = np.zeros((12, 3))

    def contact_point(self, leg):
        return self.feet[leg]

    @property
    def contact_points_view(self):  # the compiled path's (4, 3) view
        return self.feet


@pytest.mark.parametrize("retarget", [False, True])
def test_swing_feet_follow_a_changing_lean_only_when_retargeting(retarget):
    feet = np.array([[0.4, 0.3, 0.0], [-0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, -0.3, 0.0]])
    placement = FootPlacement(swing_height=0.08, raibert_gain=0.1, retarget_swing=retarget, touchdown_speed=0.3,
                              max_touchdown_delay=0.1)
    gait = TrotGait(GaitParams(duty_factor=0.6, step_frequency=2.0), placement, feet, 400.0, 40.0)
    dyn, v, touching, still = _StandingDynamics(feet), np.zeros(3), np.zeros(4, dtype=bool), np.zeros(3)
    before, after = np.array([0.01, 0.0, 0.0]), np.array([0.05, -0.02, 0.0])  # [m] a push arriving mid-swing
    for tick in range(2000):  # until the first pair lifts off, under the old lean (within a 0.5 s gait cycle)
        t = tick * 0.001
        gait.update(t, dyn, v, touching, still, before)
        if not gait.in_stance.all():
            break
    else:
        raise AssertionError("no foot lifted off in 2 s of a 2 Hz trot")
    t += 0.001
    leg = int(np.flatnonzero(~gait.in_stance)[0])
    planned = gait.foothold[leg].copy()
    gait.update(t, dyn, v, touching, still, after)
    expected = planned + (after - before) if retarget else planned
    np.testing.assert_allclose(gait.foothold[leg], expected, atol=1e-12)


def test_a_lifted_swing_rises_before_it_moves_and_comes_down_after():
    start, end = np.array([0.3, 0.2, 0.0]), np.array([0.55, 0.1, 0.02])
    duration, height, lift = 0.25, 0.14, 0.25
    for s in (0.0, 0.1, 0.25):  # rising in place
        p, v, _ = swing_reference(start, end, height, s, duration, lift)
        np.testing.assert_allclose(p[:2], start[:2]) and np.testing.assert_allclose(v[:2], 0.0, atol=1e-12)
    for s in (0.75, 0.9, 1.0):  # coming down onto the foothold
        p, v, _ = swing_reference(start, end, height, s, duration, lift)
        np.testing.assert_allclose(p[:2], end[:2]) and np.testing.assert_allclose(v[:2], 0.0, atol=1e-12)
    # Once it moves a tenth of the way, it is more than half the apex up (the plain swing: a fifth).
    p, _, _ = swing_reference(start, end, height, 0.4, duration, lift)
    assert np.linalg.norm(p[:2] - start[:2]) > 0.1 * np.linalg.norm(end[:2] - start[:2])
    p_on_time = swing_reference(start, end, height, 0.322, duration, lift)[0]
    assert p_on_time[2] - start[2] > 0.5 * height
    for s_end in (0.0, 1.0):
        _, v, a = swing_reference(start, end, height, s_end, duration, lift)
        np.testing.assert_allclose(v, 0.0, atol=1e-9) and np.testing.assert_allclose(a, 0.0, atol=1e-9)
    ds = 1e-6
    for s in (0.1, 0.37, 0.6, 0.8):
        pa, va, aa = swing_reference(start, end, height, s, duration, lift)
        pb, vb, _ = swing_reference(start, end, height, s + ds, duration, lift)
        np.testing.assert_allclose((pb - pa) / (ds * duration), va, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose((vb - va) / (ds * duration), aa, rtol=1e-3, atol=1e-3)


def _never_touching_trot(contact_decides: bool):
    """A 2 Hz trot (df 0.6) whose swing feet never find the ground: each swing is late until it gives up."""
    feet = np.array([[0.4, 0.3, 0.0], [-0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, -0.3, 0.0]])
    placement = FootPlacement(swing_height=0.08, raibert_gain=0.1, retarget_swing=False, touchdown_speed=0.3,
                              max_touchdown_delay=0.1, contact_decides=contact_decides)
    gait = TrotGait(GaitParams(duty_factor=0.6, step_frequency=2.0), placement, feet, 400.0, 40.0)
    return gait, _StandingDynamics(feet)


@pytest.mark.parametrize("contact_decides", [False, True])
def test_a_late_foot_holds_the_schedule_only_when_contact_decides(contact_decides):
    gait, dyn = _never_touching_trot(contact_decides)
    v, touching, still = np.zeros(3), np.zeros(4, dtype=bool), np.zeros(3)
    lifted, fewest = {}, 4  # leg -> time of its first lift-off; the fewest feet standing at once
    for tick in range(500):
        t = tick * 0.001
        gait.update(t, dyn, v, touching, still)
        lifted |= {leg: t for leg in range(4) if not gait.in_stance[leg] and leg not in lifted}
        fewest = min(fewest, int(gait.in_stance.sum()))
    # RF + LH lift off first (phase 0.5 + 2 t reaches df 0.6 at 0.05 s), are late from 0.25 s and give up at 0.35 s;
    # the schedule lifts LF + RH at 0.3 s. Held, they lift off once the late feet stand: at 0.35 s + 0.05 s of the
    # schedule left (the clock stood still from 0.25 s).
    assert lifted[1] == lifted[2] == pytest.approx(0.05)
    expected = 0.399 if contact_decides else 0.3
    assert lifted[0] == lifted[3] == pytest.approx(expected, abs=1.5e-3)
    assert fewest == (2 if contact_decides else 0)  # without: all four feet in the air


def test_a_stance_foot_that_falls_off_its_ground_touches_down_again_when_contact_decides():
    gait, dyn = _never_touching_trot(True)
    v, still = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    touching = np.ones(4, dtype=bool)
    gait.update(0.0, dyn, v, touching, still)  # every foot stands on the ground
    touching[1] = touching[2] = False  # LH loses it, lifted by the trunk; RF, falling
    dyn.foot_jac[3 * 1 + 2] = [0.0, 0.0, 0.5]
    dyn.foot_jac[3 * 2 + 2] = [0.0, 0.0, -0.5]
    for tick in range(1, 4):
        gait.update(tick * 0.001, dyn, v, touching, still)
    assert list(gait.in_stance) == [True, True, False, True]  # three ticks off the ground, falling: a late swing
    assert gait.swing_start[2] == pytest.approx(0.003 - gait.params.swing_duration)
    np.testing.assert_allclose(gait.foothold[2], dyn.feet[2])  # descending from where it is


@pytest.mark.parametrize("compiled", [False, True])
def test_the_apex_rises_over_ground_the_feet_found_uneven_up_to_its_maximum(compiled):
    feet = np.array([[0.4, 0.3, 0.0], [-0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, -0.3, 0.0]])
    placement = FootPlacement(swing_height=0.08, raibert_gain=0.1, retarget_swing=False, touchdown_speed=0.3,
                              max_touchdown_delay=0.1, swing_height_gain=2.0, swing_height_max=0.11)
    peaks = {}
    for bump in (None, 0.0, 0.005, 0.02):  # None: the flat floor (no ground read); else feet +-bump about a plane
        gait = TrotGait(GaitParams(duty_factor=0.6, step_frequency=2.0), placement, feet, 400.0, 40.0, compiled)
        if bump is not None:
            gait.ground = GroundEstimate(0.001)
            gait.ground.reset(feet + np.outer([1.0, -1.0, -1.0, 1.0], [0.0, 0.0, bump]))  # a saddle: RMS = bump
            assert gait.ground.unevenness == pytest.approx(bump, abs=1e-12)
        dyn, v, touching, still = _StandingDynamics(feet.copy()), np.zeros(3), np.zeros(4, dtype=bool), np.zeros(3)
        peak = -np.inf
        for tick in range(250):  # RF + LH swing from 0.05 s to 0.25 s; the foot follows its reference's acceleration
            _, acc = gait.update(tick * 0.001, dyn, v, touching, still)
            if acc is not None:
                peak = max(peak, acc[1, 2])
        peaks[bump] = peak
        expected = 0.08 if bump is None else min(0.08 + 2.0 * bump, 0.11)
        assert gait.apex == pytest.approx(expected, abs=1e-12)
        gait.reset(0.3)
        assert gait.apex == 0.08  # a new walk starts at the base apex
    # A foot held where it stands: the PD pulls it up by kp (apex - 0) at mid-swing, so a higher apex pulls harder.
    assert peaks[None] == pytest.approx(peaks[0.0]) and peaks[0.0] < peaks[0.005] < peaks[0.02]


def test_a_pair_lifting_off_under_a_foot_still_mid_swing_leaves_its_apex():
    """After a change of gait the other pair may lift off while a foot is mid-swing: that foot's swing keeps the
    apex it started with (one apex for all legs), and the next lift-off with no foot mid-swing takes the new one."""
    feet = np.array([[0.4, 0.3, 0.0], [-0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, -0.3, 0.0]])
    placement = FootPlacement(swing_height=0.08, raibert_gain=0.1, retarget_swing=False, touchdown_speed=0.3,
                              max_touchdown_delay=0.1, swing_height_gain=2.0, swing_height_max=0.11)
    gait = TrotGait(GaitParams(duty_factor=0.6, step_frequency=2.0), placement, feet, 400.0, 40.0)
    gait.ground = GroundEstimate(0.001)
    gait.ground.reset(feet)  # even ground
    dyn, v, touching, still = _StandingDynamics(feet.copy()), np.zeros(3), np.zeros(4, dtype=bool), np.zeros(3)
    apex, lifted = {}, {}
    for tick in range(700):
        t = tick * 0.001
        if tick == 100:  # RF + LH mid-swing (lifted at 0.05 s): the ground reads uneven, and the gait changes so
            gait.ground.touchdown(0, feet[0] + [0.0, 0.0, 0.05])  # that LF + RH lift off at 0.25 s, RF + LH at
            gait.set_params(GaitParams(duty_factor=0.5, step_frequency=2.0), t)  # s = 0.8 of their 0.25 s swing
        gait.update(t, dyn, v, touching, still)
        apex[tick] = gait.apex
        if not gait.in_stance[0]:
            lifted.setdefault(0, t)
    assert lifted[0] == pytest.approx(0.25, abs=2e-3)  # while RF + LH (lifted at 0.05 s, for 0.25 s) still swing
    assert apex[99] == apex[260] == 0.08  # LF + RH lifted off at 0.25 s under a swinging RF: no change
    assert apex[699] == pytest.approx(min(0.08 + 2.0 * gait.ground.unevenness, 0.11))  # the next lift-off's


def test_an_apex_below_its_base_is_refused_with_both_values():
    with pytest.raises(ValidationError, match="swing_height_max 0.05 is below swing_height 0.08"):
        FootPlacement(swing_height=0.08, raibert_gain=0.1, retarget_swing=False, touchdown_speed=0.3,
                      max_touchdown_delay=0.1, swing_height_max=0.05)
