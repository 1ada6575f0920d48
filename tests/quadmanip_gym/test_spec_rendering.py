"""The env renders the template the user asked for: the metric, the spec, reset options, the layout, the box."""

import numpy as np
import pytest

import quadmanip_gym  # noqa: F401
from controllers.template import ImpedanceTemplate
from quadmanip_gym.envs import reward
from quadmanip_gym.envs.layout import OBSERVATION, SPEC_KEYS, Entry, Layout
from quadmanip_gym.envs.sampling import impedance
from quadmanip_gym.errors import OptionError

SHORT = {"episode_duration": 1.2, "settle": 0.2, "trot_warmup": 0.3}
SPEC = {"base_mass": 92.0, "base_stiffness": 1000.0, "base_damping_ratio": 1.0,
        "ee_mass": 4.0, "ee_stiffness": 500.0, "ee_damping_ratio": 1.0}


@pytest.fixture
def trot(make_env):
    return make_env("QuadManip-Trot-v0", **SHORT)


def template_rows(spec, force, ticks=400, dt=1e-3):
    """Rows with the robot replaced by the spec's template itself (robot = commanded = spec template)."""
    t = ImpedanceTemplate(impedance(spec), dt)
    rows = np.zeros((ticks, reward.N_COLUMNS))
    for k in range(ticks):
        b, e = t.base_displacement, t.ee_displacement
        rows[k, :18] = np.r_[b, e, b, e, b, e]
        rows[k, reward.FORCE] = force
        t.step(force)
    return rows


def test_the_error_of_the_template_itself_is_zero():
    rows = template_rows(SPEC, np.array([40.0, -10.0, 5.0]))
    errors = reward.segment_errors(rows, reward.error_scale(SPEC, 40.0, 0.02))
    assert errors.render == (0.0, 0.0) and errors.track == (0.0, 0.0)
    assert errors.render_mm == {"base": [0.0] * 3, "ee": [0.0] * 3}
    assert np.abs(rows[:, reward.ROBOT_EE]).max() > 0.01  # the template did move


def test_the_error_is_the_rms_3d_distance_over_the_spec_scale():
    rows = np.zeros((4, reward.N_COLUMNS))
    rows[:, reward.ROBOT_EE] = [[0.003, 0.004, 0.0]] * 2 + [[0.0, 0.0, 0.0]] * 2  # 5 mm on half the ticks
    scale = reward.error_scale(SPEC, 50.0, 0.02)
    assert scale == pytest.approx((0.05, 0.15))  # F / K_b, F / K_b + F / K_e
    errors = reward.segment_errors(rows, scale)
    assert errors.render[1] == pytest.approx(np.sqrt(0.5 * 0.005**2) / 0.15)
    assert errors.render_mm["ee"] == pytest.approx([1e3 * np.sqrt(0.5 * 0.003**2), 1e3 * np.sqrt(0.5 * 0.004**2), 0.0])
    assert reward.error_scale(SPEC, 1.0, 0.02) == (0.02, 0.02)  # a weak push: the floor


def test_reset_returns_the_whole_spec_and_observes_it(trot):
    obs, info = trot.reset(seed=3)
    assert set(info["spec"]) == set(SPEC_KEYS)
    np.testing.assert_allclose(OBSERVATION.read(obs, "spec"), np.log10([info["spec"][k] for k in SPEC_KEYS]), rtol=1e-6)
    cfg = trot.unwrapped.cfg.spec
    for key, value in info["spec"].items():
        low, high = getattr(cfg, key)
        assert low <= value <= high


def test_pinned_spec_force_and_command_are_honoured(trot):
    force = {"kind": "step", "magnitude": 35.0, "direction": [0.0, 1.0, 0.0], "onset": 0.3}
    _, info = trot.reset(seed=1, options={"spec": SPEC, "force": force, "command": [0.2, -0.05]})
    assert info["spec"] == SPEC
    assert info["force_profile"]["magnitude"] == 35.0 and info["force_profile"]["direction"] == (0.0, 1.0, 0.0)
    assert info["command_velocity"] == [0.2, -0.05]
    _, _, _, _, step = trot.step(np.zeros(8))
    assert step["parameters"]["ee_stiffness"] == pytest.approx(500.0)
    _, info = trot.reset(seed=1, options={"spec": {"ee_mass": 9.0}})  # a partial spec: the rest is sampled
    assert info["spec"]["ee_mass"] == 9.0 and info["spec"]["base_mass"] != 92.0


@pytest.mark.parametrize("options, message", [
    ({"frobnicate": 1}, r"unknown reset option\(s\) \['frobnicate'\]; valid keys: \['spec', 'force', 'command', 'plant', 'terrain'\]"),
    ({"spec": {"ee_mass": 50.0}}, r"spec ee_mass = 50.0 is outside its range \[0.4, 10.0\]"),
    ({"spec": {"mass": 5.0}}, r"unknown spec key\(s\) \['mass'\]; valid keys"),
    ({"force": {"kind": "step", "magnitude": -3}}, r"bad force option .*magnitude"),
    ({"force": {"kind": "kick"}}, r"bad force option"),
    ({"command": [0.5, 0.0]}, r"command vx = 0.5 m/s is outside its range \[0.0, 0.3\]"),
    ({"command": [0.1]}, r"the command option must be \[vx, vy\]"),
])
def test_bad_options_are_refused_with_the_valid_keys_and_ranges(trot, options, message):
    with pytest.raises(OptionError, match=message):
        trot.reset(seed=0, options=options)


def test_step_before_reset_is_a_clear_error(make_env):
    env = make_env("QuadManip-Stance-v0", **SHORT)
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.unwrapped.step(np.zeros(6))


def test_at_the_zero_action_rendering_and_tracking_are_the_same_and_other_gains_do_not_move_the_scale(trot):
    force = {"kind": "step", "magnitude": 40.0, "direction": [1.0, 0.0, 0.0], "onset": 0.1}
    _, info = trot.reset(seed=2, options={"spec": SPEC, "force": force})
    _, _, _, _, step = trot.step(np.zeros(8))
    assert step["render_error"] == pytest.approx(step["track_error"], rel=1e-12)  # commanded = spec
    assert step["render_error"] > 0
    scale = info["error_scale_m"]
    _, _, _, _, stiff = trot.step(np.r_[np.ones(6), 0.0, 0.0])  # every gain at the top of its scale
    assert stiff["render_error"] != pytest.approx(stiff["track_error"])  # now two different templates
    assert step["error_scale_m"] == stiff["error_scale_m"] == scale  # no action changes the scale
    assert stiff["spec_deviation"] == pytest.approx(np.log(trot.unwrapped.cfg.actions.ee_mass_scale[1]))


def test_a_pushs_magnitude_is_capped_at_what_the_spec_can_render(make_env):
    env = make_env("QuadManip-Trot-v0", **SHORT, spec={"ee_mass": [0.4, 0.4], "ee_stiffness": [300.0, 300.0]},
                   force={"kinds": ["step"], "magnitude": [60.0, 60.0]})
    _, info = env.reset(seed=0)
    cap = min(0.5 * np.e * np.sqrt(300.0 * 0.4), 0.08 * 300.0)  # max_template_speed, max_ee_deflection
    assert info["force_profile"]["magnitude"] == pytest.approx(cap) and cap < 60.0


@pytest.mark.parametrize("gait, run_as, clamped", [
    ("gp1", (1 - 0.22 * 1.6, 1.6), ["step_frequency", "duty_factor"]),
    ("gp2", (0.65, 1.6), ["step_frequency"]),  # 1 - 0.22 x 1.6 = 0.648: its duty factor is already enough
    ("gp3", (1 - 0.22 * 1.8, 1.8), ["duty_factor"]),
    ("gp4", (0.65, 1.8), []),  # a swing of 0.19 s at 1.8 Hz: its own gait
])
def test_the_unsafe_gait_corner_is_clamped_and_reported(trot, gait, run_as, clamped):
    from quadmanip_gym.envs.baselines import FixedGainPolicy

    trot.reset(seed=0)
    _, _, _, _, info = trot.step(FixedGainPolicy(trot.unwrapped, gait)(None))
    params = trot.unwrapped.loop.gait.params
    assert (params.duty_factor, params.step_frequency) == pytest.approx(run_as)
    assert (info["parameters"]["duty_factor"], info["parameters"]["step_frequency"]) == pytest.approx(run_as)
    assert (1 - params.duty_factor) / params.step_frequency <= trot.unwrapped.cfg.actions.max_swing_duration + 1e-12
    assert info["clamped"] == clamped


def test_gain_scales_are_one_at_zero_and_map_both_ways():
    from quadmanip_gym.envs.factory import env_config
    from quadmanip_gym.envs.layout import to_action, to_physical

    ranges = env_config("QuadManip-Trot-v0").actions
    low, high = ranges.base_mass_scale
    assert to_physical(ranges, "base_mass_scale", 0.0) == 1.0
    assert (to_physical(ranges, "base_mass_scale", -1.0), to_physical(ranges, "base_mass_scale", 1.0)) == (low, high)
    for a in (-0.7, -0.2, 0.3, 0.9):
        for name in ("ee_stiffness_scale", "duty_factor"):
            assert to_action(ranges, name, to_physical(ranges, name, a)) == pytest.approx(a)
    with pytest.raises(Exception, match=r"base_mass_scale must be a range \[low <= 1, high >= 1\]"):
        env_config("QuadManip-Trot-v0", {"actions": {"base_mass_scale": [1.2, 2.0]}})


def test_the_layout_packs_and_reads_by_name():
    layout = Layout((Entry("a", 2, ""), Entry("b", 1, "")))
    v = layout.pack(a=[1.0, 2.0], b=3.0)
    assert v.tolist() == [1.0, 2.0, 3.0] and layout.read(v, "b").tolist() == [3.0]
    with pytest.raises(KeyError, match="missing"):
        layout.pack(a=[1.0, 2.0])
    assert OBSERVATION.size == 47 and OBSERVATION.slices["ground"] == slice(43, 47)  # v5 = v4 + the ground


def test_an_old_layout_checkpoint_is_refused_naming_the_change_and_v4_plays_on_the_prefix():
    from agents.common import check_compatible

    meta = {"env_id": "QuadManip-Trot-v0", "layout": "v3-spec-template", "observation_shape": [43], "action_shape": [8],
            "action_ranges": {}}
    with pytest.raises(ValueError, match=r"layout 'v3-spec-template'; this version uses 'v5-ground' \(v5: the "
                                         r"observation also holds the ground.*retrain"):
        check_compatible(meta, "QuadManip-Trot-v0", (47,), (8,), {}, play=True)
    v4 = {**meta, "layout": "v4-measured"}  # v5 extends it: a v4 tuner acts on the first 43 entries, trains on none
    check_compatible(v4, "QuadManip-Trot-v0", (47,), (8,), {}, play=True)
    with pytest.raises(ValueError, match="it can be played, not trained on"):
        check_compatible(v4, "QuadManip-Trot-v0", (47,), (8,), {})
    with pytest.raises(ValueError, match=r"obs \(40,\), action \(8,\) does not match .* obs \(43,\)"):
        check_compatible({**v4, "observation_shape": [40]}, "QuadManip-Trot-v0", (47,), (8,), {}, play=True)


def test_box_corners_and_random_policy_are_safe_ci_sized():
    """A short version of `quadmanip safety` (the 50-episode campaign is in NOTES.md)."""
    from quadmanip_gym.experiments.safety import box_safety, is_safe

    # The env's own settle and warm-up (a 0.3 s warm-up starts the gait too abruptly to judge a corner by).
    doc = box_safety("QuadManip-Trot-v0", episodes=4, env_kwargs={"episode_duration": 2.0}, n_jobs=2)
    assert doc["groups"]["corners"]["corners_visited"] == 4 and doc["corners_in_box"] == 256
    assert is_safe(doc), doc["worst_episodes"]
