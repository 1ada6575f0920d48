"""The Gymnasium suite: API checks, determinism, bad input, reward terms, rendering, vector envs, Rerun."""

import gymnasium as gym
import numpy as np
import pytest

import quadmanip_gym
from quadmanip_gym.envs.baselines import FixedGainPolicy
from quadmanip_gym.envs.layout import OBSERVATION
from quadmanip_gym.errors import ConfigError

IDS = quadmanip_gym.ENV_IDS
SHORT = {"episode_duration": 1.2, "settle": 0.2, "trot_warmup": 0.3}  # CI-sized episodes


@pytest.fixture
def make_env(make_env):
    """The shared fixture with CI-sized episodes."""
    return lambda env_id, **kwargs: make_env(env_id, **(SHORT | kwargs))


ROBOT_CASES = [(env_id, {}) for env_id in IDS] + [("QuadManip-Trot-v0", {"robot": "b1_z1"})]


@pytest.mark.parametrize("env_id, kwargs", ROBOT_CASES)
def test_gymnasium_check_env(make_env, env_id, kwargs):
    from gymnasium.utils.env_checker import check_env

    env = make_env(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id, kwargs", ROBOT_CASES)
def test_sb3_check_env(make_env, env_id, kwargs):
    from stable_baselines3.common.env_checker import check_env

    env = make_env(env_id, **kwargs)
    check_env(env.unwrapped, warn=True)


def test_the_env_runs_the_robot_it_is_given(make_env):
    """B1 + Z1 in the Trot env: its robot in info, the base spec's mass scaled to it, the tuner of another robot
    refused."""
    from agents.common import check_for_env
    from quadmanip_gym.errors import UserError

    env = make_env("QuadManip-Trot-v0", robot="b1_z1")
    _, info = env.reset(seed=3)
    assert info["robot"] == "b1_z1"
    low, high = env.unwrapped.cfg.spec.base_mass
    assert (low, high) == pytest.approx((46.0 * 0.663, 184.0 * 0.663))
    assert low <= info["spec"]["base_mass"] <= high
    assert env.unwrapped.paper_spec["base_mass"] == pytest.approx(61.0, abs=0.05)
    _, _, terminated, truncated, step_info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert not step_info["termination_reason"]
    meta = {"env_id": "QuadManip-Trot-v0", "layout": "x"}  # no robot recorded: HyQ + Gen3's
    with pytest.raises(UserError, match="trained on the robot hyq_gen3, not b1_z1"):
        check_for_env(meta, env)


def rollout(make_env, env_id, seed, steps=2):
    env = make_env(env_id)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, *_ = env.step(env.action_space.sample())
        out += [obs, np.array([reward])]
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", ["QuadManip-Trot-v0", "QuadManip-ForceDisturbance-v0"])
def test_same_seed_same_trajectory(make_env, env_id):
    a, b = rollout(make_env, env_id, 7), rollout(make_env, env_id, 7)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, rollout(make_env, env_id, 8))


def test_nan_action_is_rejected_with_its_entry(make_env):
    env = make_env("QuadManip-Stance-v0")
    env.reset(seed=0)
    action = np.zeros(6)
    action[4] = np.nan
    with pytest.raises(ValueError, match=r"QuadManip-Stance-v0: action entry 4 \(ee_stiffness_scale\) is nan"):
        env.step(action)


def test_out_of_range_action_is_clipped_and_flagged(make_env):
    env = make_env("QuadManip-Stance-v0")
    _, reset_info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(6, 3.0))
    assert info["action_clipped"]
    top = env.unwrapped.cfg.actions.ee_mass_scale[1]
    assert info["parameters"]["ee_mass_scale"] == pytest.approx(top)  # the top of its range
    assert info["parameters"]["ee_mass"] == pytest.approx(top * reset_info["spec"]["ee_mass"])
    _, _, _, _, info = env.step(np.zeros(6))
    assert not info["action_clipped"]


def test_each_reward_term_is_its_definition_recomputed_from_the_step(make_env):
    """The rendering terms from the per-axis RMS errors [mm] against the spec and the scale the spec and the push
    set (F / K_b, F / K_b + F / K_e, at least the floor); energy, fall, QP and speed-limit terms from their counts."""
    env = make_env("QuadManip-Trot-v0", reward={"speed_limit": 0.5})
    push = {"kind": "step", "magnitude": 40.0, "direction": [1, 0, 0], "onset": 0.1}
    _, reset_info = env.reset(seed=3, options={"command": [0.0, 0.0], "force": push})  # in place
    env.action_space.seed(3)  # the same actions every run (an unseeded sample made this test flaky)
    spec, w = reset_info["spec"], env.unwrapped.cfg.reward
    scales = {"base": max(40.0 / spec["base_stiffness"], w.scale_floor),
              "ee": max(40.0 / spec["base_stiffness"] + 40.0 / spec["ee_stiffness"], w.scale_floor)}
    for _ in range(2):
        _, reward, _, _, info = env.step(env.action_space.sample())
        terms, seconds = info["reward_terms"], info["segment_seconds"]
        assert set(terms) == set(type(w).model_fields) - {"scale_floor"}  # term names = weight names
        for body in ("base", "ee"):
            rms = np.sqrt(np.sum(np.square(info["render_error_mm"][body]))) / 1e3  # 3D RMS distance [m]
            assert info[f"render_error_{body}"] == pytest.approx(rms / scales[body], rel=1e-9)
            assert terms[f"render_{body}"] == pytest.approx(-getattr(w, f"render_{body}") * rms / scales[body] * seconds)
        assert info["energy_J"] > 0 and terms["energy"] == pytest.approx(-w.energy * info["energy_J"])
        assert terms["qp_failures"] == -w.qp_failures * info["qp_failures"] and terms["fall"] == 0.0
        assert w.speed_limit == 0.5 and terms["speed_limit"] == -0.5 * info["velocity_limit_hits"]
        assert reward == pytest.approx(sum(terms.values()))
        assert info["mechanical_power_W"] == pytest.approx(info["energy_J"] / info["segment_seconds"])
        # trotting in place (a random action may still drive the wrist past its speed limit: issue 28's ticks)
        assert info["cost_of_transport"] is None


def test_zero_action_is_the_spec_and_the_gait_box_centre(make_env):
    env = make_env("QuadManip-Trot-v0")
    _, info = env.reset(seed=2)
    _, _, _, _, step = env.step(np.zeros(8))
    p = step["parameters"]
    for key, value in info["spec"].items():
        assert p[key] == pytest.approx(value, rel=1e-9)
    assert (p["duty_factor"], p["step_frequency"]) == pytest.approx((0.625, 2.0))
    assert step["spec_deviation"] == pytest.approx(0.0, abs=1e-12)


def test_baseline_policy_asks_for_the_spec(make_env):
    env = make_env("QuadManip-Trot-v0")
    obs, info = env.reset(seed=5)
    policy = FixedGainPolicy(env.unwrapped, "gp4")
    _, _, _, _, step_info = env.step(policy(obs))
    p = step_info["parameters"]
    assert p["ee_mass"] == pytest.approx(info["spec"]["ee_mass"], rel=1e-5)
    assert p["base_stiffness"] == pytest.approx(info["spec"]["base_stiffness"], rel=1e-5)
    assert p["duty_factor"] == pytest.approx(0.65) and p["step_frequency"] == pytest.approx(1.8)
    assert step_info["spec_deviation"] == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize(
    "kwargs, field", [({"episode_duration": -1.0}, "episode_duration"), ({"reward": {"render_ee": -1.0}}, "reward.render_ee"),
                      ({"frobnicate": 1}, "frobnicate")]
)
def test_bad_make_kwargs_fail_at_construction(kwargs, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        gym.make("QuadManip-Stance-v0", **kwargs)


def test_rgb_array_render_is_not_blank(make_env):
    env = make_env("QuadManip-Stance-v0", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    assert image.std() > 10  # a scene, not a flat colour


def _alone(make, seeds, actions):
    """Each seed's env stepped alone with the same actions: (observations, rewards) per step, stacked."""
    envs = [make() for _ in seeds]
    obs = [[env.reset(seed=seed)[0] for env, seed in zip(envs, seeds)]]
    rewards = []
    for action in actions:
        steps = [env.step(a) for env, a in zip(envs, action)]
        obs.append([o for o, *_ in steps])
        rewards.append([r for _, r, *_ in steps])
    for env in envs:
        env.close()
    return np.array(obs), np.array(rewards)


def _vector(envs, seeds, actions):
    obs = [envs.reset(seed=list(seeds))[0]]
    rewards = []
    for action in actions:
        o, r, *_ = envs.step(action)
        obs.append(o)
        rewards.append(r)
    envs.close()
    return np.array(obs), np.array(rewards)


def test_a_sync_vector_env_steps_each_env_as_alone(make_env):
    """Its sub-envs are the envs themselves, seeded apart: the same trajectories as each env alone."""
    make = lambda: make_env("QuadManip-Stance-v0", **SHORT)  # noqa: E731
    actions = np.random.default_rng(0).uniform(-1, 1, (2, 2, 6)).astype(np.float32)
    vector = _vector(gym.vector.SyncVectorEnv([make for _ in range(2)]), (0, 1), actions)
    alone = _alone(make, (0, 1), actions)
    np.testing.assert_array_equal(vector[0], alone[0])
    np.testing.assert_array_equal(vector[1], alone[1])
    assert not np.array_equal(vector[0][:, 0], vector[0][:, 1])  # two seeds, two episodes


def test_rerun_recording_round_trip(make_env, tmp_path):
    import rerun

    path = tmp_path / "run.rrd"
    env = make_env("QuadManip-Stance-v0", rerun=f"save:{path}")
    env.reset(seed=0)
    env.step(np.zeros(6))
    env.close()
    paths = {str(c.entity_path) for c in rerun.chunk.RrdReader(str(path)).stream().to_chunks()}
    assert "/plots/base/x/actual" in paths and "/plots/ee/x/reference" in paths
    assert "/world/robot/trunk" in paths and any(p.startswith("/world/robot/gen3_") for p in paths)
    # a panel per arm joint: angle, speed and the speed limits drawn beside it
    assert {f"/plots/arm/joint_{k}/{s}" for k in range(1, 8) for s in ("q", "qd", "qd_max", "qd_min")} <= paths
    assert {f"/plots/arm/joint_{k}/{s}" for k in (2, 4, 6) for s in ("q_min", "q_max")} <= paths  # joints with a range
    assert "/plots/arm/joint_1/q_min" not in paths  # joint 1 turns freely


def test_an_async_vector_env_in_subprocesses_gives_the_same_trajectories():
    make = lambda: gym.make("QuadManip-Trot-v0", **SHORT)  # noqa: E731
    actions = np.random.default_rng(1).uniform(-1, 1, (2, 2, 8)).astype(np.float32)
    vector = _vector(gym.vector.AsyncVectorEnv([make for _ in range(2)]), (0, 1), actions)
    alone = _alone(make, (0, 1), actions)
    np.testing.assert_array_equal(vector[0], alone[0])
    np.testing.assert_array_equal(vector[1], alone[1])


def test_trot_with_a_sampled_velocity_command(make_env):
    env = make_env("QuadManip-Trot-v0", command_speed=[0.1, 0.3], command_lateral=[-0.1, 0.1])
    obs, info = env.reset(seed=4)
    vx, vy = info["command_velocity"]
    assert 0.1 <= vx <= 0.3 and -0.1 <= vy <= 0.1
    obs, *_ = env.step(FixedGainPolicy(env.unwrapped)(obs))
    np.testing.assert_allclose(OBSERVATION.read(obs, "command"), [vx, vy], rtol=1e-6)  # the command is observed


@pytest.mark.parametrize("step_frequency", [1.8, 1.806, 2.3])
def test_a_trot_episode_covers_its_duration_whatever_the_step_frequency(make_env, step_frequency):
    """The last segment is cut at the episode's duration: no gait buys a shorter (cheaper) or pays a longer one."""
    from quadmanip_gym.envs.layout import action_names, to_action

    env = make_env("QuadManip-Trot-v0", plant="ideal", episode_duration=2.0).unwrapped
    names = action_names(True)
    action = np.array([to_action(env.cfg.actions, n, step_frequency) if n == "step_frequency" else 0.0 for n in names])
    env.reset(seed=0)
    seconds, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(action)
        seconds.append(info["segment_seconds"])
        done = terminated or truncated
    assert truncated and not terminated
    assert sum(seconds) == pytest.approx(2.0, abs=1e-9) and env.loop.time == pytest.approx(2.0, abs=1e-9)
    assert seconds[0] == pytest.approx(round(1000 / step_frequency) / 1000) and seconds[-1] <= seconds[0]


def test_render_then_train_does_not_crash():
    """Regression: triton (pulled in by torch's optimisers) after an EGL context used to segfault."""
    import subprocess
    import sys

    code = (
        "import gymnasium as gym, quadmanip_gym\n"
        "env = gym.make('QuadManip-Stance-v0', render_mode='rgb_array', episode_duration=0.5, settle=0.1)\n"
        "env.reset(seed=0); env.render()\n"
        "from stable_baselines3 import PPO\n"
        "PPO('MlpPolicy', env.unwrapped, n_steps=8, batch_size=8, device='cpu')\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-2000:]


def test_force_disturbance_in_trot_mode(make_env):
    env = make_env("QuadManip-ForceDisturbance-v0", mode="trot")
    obs, info = env.reset(seed=11)
    assert env.action_space.shape == (8,) and info["force_profile"]["kind"] in {"step", "impulse", "ramp", "chirp"}
    _, _, terminated, _, step = env.step(np.zeros(8))
    assert not terminated and step["parameters"]["duty_factor"] == pytest.approx(0.625)  # the gait box centre
    env.close()


@pytest.mark.parametrize("shield", [True, False])
def test_the_shield_raises_a_soft_commanded_ee_only_when_on(make_env, shield):
    env = make_env("QuadManip-ForceDisturbance-v0", plant="ideal", shield=shield, **SHORT)
    options = {"spec": {"ee_mass": 0.5, "ee_stiffness": 400.0},
               "force": {"kind": "step", "magnitude": 60.0, "direction": [1, 0, 0], "onset": 0.1}}
    _, reset_info = env.reset(seed=0, options=options)
    action = np.zeros(6, dtype=np.float32)
    action[3] = -1.0  # the lowest commanded EE mass
    _, _, _, _, info = env.step(action)
    commanded = info["parameters"]["ee_mass_scale"] * reset_info["spec"]["ee_mass"]
    if shield:
        assert "ee_mass" in info["clamped"] and info["parameters"]["ee_mass"] > commanded
    else:
        assert info["clamped"] == [] and info["parameters"]["ee_mass"] == pytest.approx(commanded)
