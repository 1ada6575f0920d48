"""The paired baseline (agents.paired): the shadow plays the same episode, so a policy that acts as the baseline
gets a zero reward, and the true reward is the unpaired env's."""

import gymnasium as gym
import numpy as np
import yaml

import quadmanip_gym  # noqa: F401
from agents.common import make_env, read_meta
from agents.jobs import TrainJob
from agents.origin import make_origin
from agents.paired import Baseline
from agents.train import train
from quadmanip_gym.envs.layout import action_names

TINY = {"episode_duration": 0.6, "settle": 0.1, "segment_duration": 0.2, "plant": "random"}  # noise streams too
ENV = "QuadManip-Stance-v0"


def _play(env, actions, seed):
    env.reset(seed=seed)
    out = []
    for action in actions:
        _, reward, ended, cut, info = env.step(action)
        out.append((reward, info))
        if ended or cut:
            break
    return out


def test_a_policy_playing_the_baseline_earns_zero_and_keeps_its_true_reward():
    names = action_names(trot=False)
    origin = make_origin({"ee_mass_scale": -0.5, "base_damping_ratio_scale": 0.3}, list(names))
    baseline = Baseline(origin, len(names))
    paired, plain = make_env(ENV, TINY, baseline), gym.make(ENV, **TINY)
    same = [baseline.action(None)] * 3
    rows, reference = _play(paired, same, seed=7), _play(plain, same, seed=7)
    assert len(rows) == len(reference) == 3
    for (reward, info), (true, _) in zip(rows, reference):
        assert reward == 0.0 and info["reward"] == true == info["baseline_reward"]
    other = [np.zeros(len(names), dtype=np.float32)] * 3
    rows, reference = _play(paired, other, seed=7), _play(plain, other, seed=7)
    for (reward, info), (true, _) in zip(rows, reference):
        assert info["reward"] == true and reward == true - info["baseline_reward"] and reward != 0.0
    assert rows[0][1]["segment_seconds"] == 2 * reference[0][1]["segment_seconds"]  # the budget counts both


def test_unseeded_episodes_follow_the_env_stream():
    a, b = (make_env(ENV, TINY, Baseline(None, 6)) for _ in range(2))
    a.reset(seed=3), b.reset(seed=3)
    first = a.reset()[0], b.reset()[0]  # the next episodes: drawn from each env's own stream, the same
    np.testing.assert_array_equal(*first)
    assert not np.array_equal(first[0], a.reset()[0])


def test_a_paired_run_records_it_and_keeps_it_on_resume(tmp_path):
    cfg = yaml.safe_load(open("configs/agents.yaml"))
    cfg["common"]["paired_baseline"] = True
    (tmp_path / "agents.yaml").write_text(yaml.safe_dump(cfg))
    folder = tmp_path / "run"
    smoke = {"n_steps": 16, "batch_size": 16, "n_epochs": 1}
    train(TrainJob(ENV, timesteps=16, n_envs=1, seed=4, out=folder, env_kwargs=TINY, hyperparameters=smoke,
                   config=str(tmp_path / "agents.yaml"), action_origin={"ee_mass_scale": -0.5}), progress=False)
    assert read_meta(folder)["paired_baseline"] is True
    result = train(TrainJob(ENV, timesteps=32, out=folder, resume=True), progress=False)  # the shipped config: off
    assert result.timesteps >= 32 and read_meta(folder)["paired_baseline"] is True
