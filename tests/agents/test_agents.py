"""Training, checkpoints, evaluation and the Optuna baseline, on CI-sized episodes."""

import json

import numpy as np
import optuna
import pytest

import quadmanip_gym
from agents.common import check_compatible, read_meta
from agents.evaluate import _run, evaluate
from agents.export import TunerPolicy
from agents.jobs import EvaluationJob, TrainJob
from agents.optuna_baseline import optimize, optimize_parallel, storage_from
from agents.train import train
from quadmanip_gym.envs.factory import env_config
from quadmanip_gym.envs.layout import OBSERVATION, action_ranges
from quadmanip_gym.errors import ConfigError

OBS = OBSERVATION.size
TINY = {"episode_duration": 0.6, "settle": 0.1, "trot_warmup": 0.1, "segment_duration": 0.2}
SMOKE = {"n_steps": 32, "batch_size": 32, "n_epochs": 1}


@pytest.mark.parametrize("env_id", quadmanip_gym.ENV_IDS)
def test_training_smoke_run(env_id, tmp_path):
    result = train(TrainJob(env_id, timesteps=64, n_envs=2 if env_id.endswith("Trot-v0") else 1, seed=3,
                            out=tmp_path, env_kwargs=TINY, hyperparameters=SMOKE), progress=False)
    assert result.timesteps >= 64 and result.simulated_seconds > 0
    meta = read_meta(tmp_path)
    assert meta["env_id"] == env_id and meta["num_timesteps"] == result.timesteps
    for name in ("model.zip", "vecnormalize.pkl", "rng.pkl", "learning_curve.csv"):
        assert (tmp_path / name).exists()


@pytest.fixture(scope="module")
def training(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tuner")
    return train(TrainJob("QuadManip-Stance-v0", timesteps=64, n_envs=1, seed=5, out=folder, env_kwargs=TINY,
                          hyperparameters=SMOKE), progress=False)


@pytest.fixture(scope="module")
def trained(training):
    return training.folder


def test_the_saved_tuner_acts_as_the_model_as_trained(training, make_env):
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    loaded = TunerPolicy(training.folder, env)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        np.testing.assert_allclose(loaded(obs), training.policy(obs), rtol=0, atol=1e-6)
        assert np.any(loaded(obs) != 0)  # a real action, not a default
        obs, *_ = env.step(loaded(obs))


def test_resume_continues_the_step_count(trained, tmp_path):
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(trained, folder)
    before = read_meta(folder)["num_timesteps"]
    result = train(TrainJob("QuadManip-Stance-v0", timesteps=before + 32, out=folder, resume=True), progress=False)
    assert result.timesteps == before + 32
    assert read_meta(folder)["simulated_seconds"] > read_meta(trained)["simulated_seconds"]


def test_resume_reads_env_and_algorithm_from_the_checkpoint_and_refuses_contradictions(trained, tmp_path, capsys):
    import shutil

    from agents.cli import main

    folder = tmp_path / "run"
    shutil.copytree(trained, folder)
    before = read_meta(folder)["num_timesteps"]
    assert main(["train", "--resume", str(folder), "--timesteps", str(before + 32)]) == 0  # no --env: a Stance run
    assert read_meta(folder)["num_timesteps"] == before + 32 and read_meta(folder)["env_id"] == "QuadManip-Stance-v0"
    for flag, value, recorded in (("--env", "QuadManip-Trot-v0", "QuadManip-Stance-v0"), ("--algo", "sac", "ppo")):
        assert main(["train", "--resume", str(folder), flag, value, "--timesteps", str(before + 64)]) == 2
        err = capsys.readouterr().err
        assert f"{flag} {value} contradicts the checkpoint" in err and recorded in err
    assert read_meta(folder)["num_timesteps"] == before + 32  # refused before training


def test_resume_on_other_env_kwargs_goes_on_with_them_and_records_the_stage_before(trained, tmp_path):
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(trained, folder)
    before = read_meta(folder)["num_timesteps"]
    longer = TINY | {"episode_duration": 0.8}
    train(TrainJob("QuadManip-Stance-v0", timesteps=before + 32, out=folder, resume=True, env_kwargs=longer),
          progress=False)
    meta = read_meta(folder)
    assert meta["env_kwargs"] == longer and meta["stages"] == [{"until_step": before, "env_kwargs": TINY}]
    train(TrainJob("QuadManip-Stance-v0", timesteps=before + 64, out=folder, resume=True), progress=False)
    assert read_meta(folder)["env_kwargs"] == longer and len(read_meta(folder)["stages"]) == 1  # kept, not undone


def test_sac_resume_keeps_its_replay_buffer(tmp_path):
    from stable_baselines3 import SAC

    train(TrainJob("QuadManip-Stance-v0", algo="sac", timesteps=40, n_envs=1, seed=2, out=tmp_path, env_kwargs=TINY,
                   hyperparameters={"learning_starts": 16, "batch_size": 16}), progress=False)
    assert SAC.load(tmp_path / "model.zip").num_timesteps == 40
    train(TrainJob("QuadManip-Stance-v0", timesteps=56, out=tmp_path, resume=True), progress=False)
    model = SAC.load(tmp_path / "model.zip")
    model.load_replay_buffer(tmp_path / "replay_buffer.pkl")
    assert model.num_timesteps == 56 and model.replay_buffer.size() == 56  # the first 40 transitions kept
    (tmp_path / "replay_buffer.pkl").unlink()  # e.g. a shipped tuner: no buffer to resume from
    train(TrainJob("QuadManip-Stance-v0", timesteps=64, out=tmp_path, resume=True), progress=False)
    assert SAC.load(tmp_path / "model.zip").learning_starts == 16 + 56  # refills before updating again


def test_the_gait_clamp_is_recorded_and_checked(trained):
    from quadmanip_gym.envs.layout import gait_clamp

    meta = read_meta(trained)
    assert meta["gait_clamp"] == {}  # a Stance run: no gait
    cfg = env_config("QuadManip-Trot-v0")
    ranges, clamp = action_ranges(cfg), gait_clamp(cfg)
    assert clamp == {"min_step_frequency": cfg.actions.min_step_frequency,
                     "max_swing_duration": cfg.actions.max_swing_duration}
    trot = {**meta, "env_id": "QuadManip-Trot-v0", "action_shape": [8], "action_ranges": ranges, "gait_clamp": clamp}
    check_compatible(trot, "QuadManip-Trot-v0", (OBS,), (8,), ranges, clamp)  # the same clamp: accepted
    other = clamp["max_swing_duration"] + 0.03
    with pytest.raises(ValueError, match=rf"gait clamp .*'max_swing_duration': {clamp['max_swing_duration']}.*"
                                         rf"'max_swing_duration': {other}"):
        check_compatible(trot, "QuadManip-Trot-v0", (OBS,), (8,), ranges, {**clamp, "max_swing_duration": other})
    older = {k: v for k, v in trot.items() if k != "gait_clamp"}  # e.g. trot-sac-s7, made before it was recorded
    with pytest.warns(UserWarning, match="records no gait clamp"):
        check_compatible(older, "QuadManip-Trot-v0", (OBS,), (8,), ranges, clamp)


def test_wrong_env_checkpoint_is_refused(trained, make_env):
    meta = read_meta(trained)
    ranges = action_ranges(env_config("QuadManip-Stance-v0"))
    check_compatible(meta, "QuadManip-Stance-v0", (OBS,), (6,), ranges)  # its own env: accepted
    with pytest.raises(ValueError, match="trained on QuadManip-Stance-v0, not QuadManip-Trot-v0"):
        check_compatible(meta, "QuadManip-Trot-v0", (OBS,), (8,), ranges)
    with pytest.raises(ValueError, match="layout"):
        check_compatible(meta, "QuadManip-Stance-v0", (40,), (6,), ranges)
    other = action_ranges(env_config("QuadManip-Stance-v0", {"actions": {**ranges, "ee_mass_scale": [0.8, 1.25]}}))
    with pytest.raises(ValueError, match=r"action ranges .*'ee_mass_scale': \[0.8, 1.25\]"):
        check_compatible(meta, "QuadManip-Stance-v0", (OBS,), (6,), other)  # same shapes, other gains
    env = make_env("QuadManip-Trot-v0", **TINY).unwrapped
    with pytest.raises(ValueError, match="trained on QuadManip-Stance-v0"):
        TunerPolicy(trained, env)  # the evaluation path refuses it too


def test_evaluate_writes_every_policy(trained, tmp_path):
    doc = evaluate(EvaluationJob("QuadManip-Stance-v0", model=trained, episodes=2, out=tmp_path, optuna_budget=0.5,
                                 env_kwargs=TINY))
    saved = json.loads((tmp_path / "evaluation.json").read_text())
    assert saved == json.loads(json.dumps(doc))
    assert set(saved["contexts"]) == {"train_like"} and set(saved["overall"]) == {"tuner", "spec", "random", "optuna"}
    for name, stats in saved["contexts"]["train_like"]["policies"].items():
        assert set(stats) == {"reward_mean", "reward_std", "render_err_mean", "render_err_std", "track_err_mean",
                              "energy_mean", "spec_dev_mean", "clamped_share", "falls", "qp_failures",
                              "velocity_limit_hits"}
        assert stats["reward_mean"] < 0 and stats["render_err_mean"] > 0 and stats["energy_mean"] > 0
        assert stats["render_err_std"] >= 0 and 0 <= stats["clamped_share"] <= 1
        assert stats == saved["overall"][name] | {"reward_std": stats["reward_std"]}  # one context: overall = it
    spec = saved["contexts"]["train_like"]["policies"]["spec"]
    assert spec["spec_dev_mean"] == 0 and spec["render_err_mean"] == pytest.approx(spec["track_err_mean"])
    assert saved["episodes"] == 2 and saved["env"] == "QuadManip-Stance-v0"
    assert (tmp_path / "suite.png").exists() and "## train_like" in (tmp_path / "evaluation.md").read_text()


def test_the_suite_smoke_runs_one_episode_per_context(tmp_path):
    from agents.evaluate import load_suite

    doc = evaluate(EvaluationJob("QuadManip-Trot-v0", episodes=1, out=tmp_path, optuna_budget=0.5, env_kwargs=TINY,
                                 contexts=None))
    assert set(doc["contexts"]) == set(load_suite("QuadManip-Trot-v0")) and len(doc["contexts"]) >= 10
    # Without --model the shipped Trot tuner plays, and beside it its origin (a residual's start).
    assert set(doc["overall"]) == {"gp1", "gp2", "gp3", "gp4", "random", "optuna", "tuner", "origin"}
    lateral = doc["contexts"]["lateral_push"]
    assert lateral["overrides"] == {"force": {"kinds": ["step"], "directions": "y"}}
    with pytest.raises(ConfigError, match=r"unknown context\(s\) \['nope'\]"):
        evaluate(EvaluationJob("QuadManip-Trot-v0", episodes=1, out=tmp_path, optuna_budget=0.5, env_kwargs=TINY,
                               contexts=("nope",)))


def test_evaluation_episodes_do_not_depend_on_the_number_of_processes(trained):
    jobs = [(c, o, name, spec, 10**6 + i) for c, o in (("a", {}), ("b", {"force": {"directions": "z"}}))
            for name, spec in (("tuner", str(trained)), ("spec", None), ("random", None)) for i in range(2)]
    serial = _run("QuadManip-Stance-v0", TINY, jobs, 1, None)
    parallel = _run("QuadManip-Stance-v0", TINY, jobs, 2, None)
    assert serial == parallel
    assert serial[0] != serial[6]  # the contexts differ


def test_optuna_study_on_a_journal_file(tmp_path):
    storage = f"journal:{tmp_path / 'study.log'}"
    first = optimize("QuadManip-Stance-v0", budget_seconds=0.5, storage=storage, paired_episodes=1, env_kwargs=TINY)
    assert first["trials"] == 1  # one trial of 0.6 s spends the 0.5 s budget
    second = optimize("QuadManip-Stance-v0", budget_seconds=1.0, storage=storage, paired_episodes=1, env_kwargs=TINY)
    assert second["trials"] == 2  # the study continued from the file: two trials in all
    assert (tmp_path / "study.log").stat().st_size > 0
    trials = optuna.load_study(study_name="quadmanip-QuadManip-Stance-v0", storage=storage_from(storage)).trials
    sampled = [t for t in trials if t.value is not None][-1]  # the rest of the starts wait, queued
    bounds = sampled.distributions["ee_mass_scale"]
    assert (bounds.low, bounds.high) == (-1.0, 1.0)  # the tuner's own parametrisation


@pytest.mark.parametrize("paired", [None, 1])
def test_paired_optuna_trials_play_the_same_episodes(tmp_path, paired):
    """Two trials of one vector score the same with paired episodes, and differ on fresh ones."""
    storage = f"journal:{tmp_path / 'study.log'}"
    name = "quadmanip-QuadManip-Stance-v0"  # optimize's study of one vector for the env
    study = optuna.create_study(direction="maximize", storage=storage_from(storage), study_name=name)
    study.set_user_attr("paired_episodes", paired)  # what optimize records when it makes a study
    for _ in range(2):
        study.enqueue_trial({"base_mass_scale": 0.3, "base_stiffness_scale": 0.0, "base_damping_ratio_scale": 0.0,
                             "ee_mass_scale": -0.2, "ee_stiffness_scale": 0.0, "ee_damping_ratio_scale": 0.1})
    optimize("QuadManip-Stance-v0", budget_seconds=1.0, storage=storage, paired_episodes=paired, env_kwargs=TINY)
    first, second = (t.value for t in optuna.load_study(study_name=name, storage=storage_from(storage)).trials[:2])
    assert (first == second) == (paired is not None)


def test_a_study_is_continued_only_with_its_own_pairing(tmp_path):
    storage = f"journal:{tmp_path / 'study.log'}"
    optimize("QuadManip-Stance-v0", budget_seconds=0.5, storage=storage, paired_episodes=1, env_kwargs=TINY)
    with pytest.raises(ValueError, match="ran with paired episodes = 1, not None"):
        optimize("QuadManip-Stance-v0", budget_seconds=1.0, storage=storage, env_kwargs=TINY)


@pytest.mark.parametrize("paired", [0, 101, 2.5])
def test_a_bad_paired_episode_count_is_a_clear_error(paired):
    with pytest.raises(ValueError, match=f"paired episodes .* in \\[1, 100\\], got {paired}"):
        optimize("QuadManip-Stance-v0", budget_seconds=1.0, paired_episodes=paired)


@pytest.mark.parametrize("budget", [0.0, -1.0, float("nan")])
def test_a_bad_optuna_budget_is_a_clear_error(budget):
    with pytest.raises(ValueError, match="Optuna budget must be .* > 0"):
        optimize_parallel(2, None, env_id="QuadManip-Stance-v0", budget_seconds=budget)


def test_optuna_processes_share_a_journal_and_report_progress(tmp_path):
    """Two processes, one study and budget; the progress callback stays in this process (it is not picklable)."""
    reported = []
    result = optimize_parallel(2, f"journal:{tmp_path / 'study.log'}", progress=lambda s: reported.append(s),
                               env_id="QuadManip-Stance-v0", budget_seconds=0.5, paired_episodes=1, env_kwargs=TINY)
    # One trial (0.6 s) spends the 0.5 s budget; the other process may start before it ends (2 trials)
    # or after (it then sees the budget spent and runs none): which one is a race, so both are right.
    assert 1 <= result["trials"] <= 2 and result["simulated_s"] >= 0.5
    assert sum(reported) == pytest.approx(result["simulated_s"])


@pytest.mark.slow
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_saves_a_subprocess_run(tmp_path, signame):
    """SIGINT (even one a background shell would ignore) or SIGTERM mid-training (SubprocVecEnv): the run
    stops, saves and can be resumed."""
    import signal
    import subprocess
    import sys
    import time

    code = (
        "from agents.train import TrainJob, train\n"
        "if __name__ == '__main__':\n"
        f"    train(TrainJob('QuadManip-Trot-v0', timesteps=100000, n_envs=2, seed=2, out={str(tmp_path)!r},\n"
        f"                   env_kwargs={TINY!r}, hyperparameters={SMOKE!r}), progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.time() + 240
    while not (tmp_path / "learning_curve.csv").exists() and time.time() < deadline:
        time.sleep(1)
    time.sleep(20)  # let it learn for a while
    proc.send_signal(getattr(signal, signame))
    assert proc.wait(timeout=120) == 0
    assert read_meta(tmp_path)["num_timesteps"] > 0


def test_initial_action_std_per_entry(tmp_path):
    """train() applies the config's per-entry std to PPO's log std; an unknown entry name is refused."""
    import yaml
    from stable_baselines3 import PPO

    from agents.train import _set_initial_policy
    from quadmanip_gym.config import read_yaml
    from quadmanip_gym.errors import ConfigError

    config = read_yaml("agents")
    config["QuadManip-Stance-v0"] = {"initial_action_std": {"ee_mass_scale": 0.05}}
    path = tmp_path / "agents.yaml"
    path.write_text(yaml.safe_dump(config))
    run = train(TrainJob("QuadManip-Stance-v0", timesteps=64, n_envs=1, seed=0, out=tmp_path / "run", config=path,
                         env_kwargs=TINY, hyperparameters=SMOKE), progress=False)
    std = PPO.load(run.folder / "model.zip", device="cpu").policy.log_std.detach().exp().numpy()
    assert std[3] == pytest.approx(0.05, rel=0.02)  # as configured (two small PPO updates since)
    assert std[0] == pytest.approx(np.exp(-1.6), rel=0.02)  # the others keep log_std_init
    with pytest.raises(ConfigError, match="duty_factor"):
        _set_initial_policy(PPO.load(run.folder / "model.zip", device="cpu"), "ppo", {"duty_factor": 0.1}, 6, False)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_new_residual_tuner_starts_exactly_at_its_origin_with_the_configured_std(tmp_path, algo):
    """A residual's mean action is its origin before any update (SAC's random head, PPO's small one, would start
    it elsewhere), and SAC's std per entry is the configured one in every state."""
    import torch
    from stable_baselines3 import PPO, SAC

    from agents.train import _set_initial_policy
    from quadmanip_gym.envs.factory import make_env

    env = make_env("QuadManip-Stance-v0", **TINY)
    try:
        model = {"ppo": PPO, "sac": SAC}[algo]("MlpPolicy", env, seed=3, device="cpu")
        _set_initial_policy(model, algo, {"ee_mass_scale": 0.1}, 6, residual=True)
        obs = torch.as_tensor(np.random.default_rng(0).normal(size=(5, *env.observation_space.shape)),
                              dtype=torch.float32)
        with torch.no_grad():
            if algo == "ppo":
                mean, std = model.policy.action_net(model.policy.mlp_extractor.forward_actor(
                    model.policy.extract_features(obs, model.policy.pi_features_extractor))), model.policy.log_std.exp()
                std = std.expand(5, -1)
            else:
                mean, log_std, _ = model.actor.get_action_dist_params(obs)
                std = log_std.exp()
        np.testing.assert_array_equal(mean.numpy(), 0.0)
        np.testing.assert_allclose(std[:, 3].numpy(), 0.1, rtol=1e-6)
    finally:
        env.close()


def test_the_oracle_takes_each_episodes_best_grid_vector():
    from agents.headroom import oracle

    results = {"grid:a": [{"reward": -3.0, "k": "a0"}, {"reward": -1.0, "k": "a1"}],
               "grid:b": [{"reward": -2.0, "k": "b0"}, {"reward": -5.0, "k": "b1"}],
               "gp4": [{"reward": 0.0, "k": "gp4"}, {"reward": 0.0, "k": "gp4"}]}  # not in the grid
    assert [r["k"] for r in oracle(results)] == ["b0", "a1"]


def test_the_headroom_grid_spans_joint_moves_and_the_whole_box():
    from agents.headroom import HEADROOM_PAIR_SCALES, headroom_grid
    from quadmanip_gym.envs.factory import make_env
    from quadmanip_gym.envs.layout import GAIN_ACTIONS, to_action

    env = make_env("QuadManip-ForceDisturbance-v0", plant="ideal")
    try:
        grid = headroom_grid(env, sobol=64)
    finally:
        env.close()
    assert len(grid) == 1 + 6 * 4 + 15 * 4 + 64
    assert set(grid["grid:spec"].values()) == {0.0}
    low, high = HEADROOM_PAIR_SCALES
    pair = grid[f"grid:ee_mass_scale={low:g},ee_damping_ratio_scale={high:g}"]
    assert pair["ee_mass_scale"] == pytest.approx(to_action(env.cfg.actions, "ee_mass_scale", low))
    assert pair["ee_damping_ratio_scale"] == pytest.approx(to_action(env.cfg.actions, "ee_damping_ratio_scale", high))
    assert {k for k, v in pair.items() if v != 0.0} == {"ee_mass_scale", "ee_damping_ratio_scale"}
    sobol = np.array([[v[n] for n in GAIN_ACTIONS] for k, v in grid.items() if k.startswith("grid:sobol")])
    assert sobol.shape == (64, 6) and np.all(np.abs(sobol) <= 1.0)
    assert np.all(sobol.min(axis=0) < -0.9) and np.all(sobol.max(axis=0) > 0.9)  # every gain over its whole range


def test_an_interrupted_evaluation_resumes_from_its_episode_file(tmp_path):
    jobs = [("train_like", {}, "spec", None, 10**6 + i) for i in range(2)]
    cache = tmp_path / "episodes.jsonl"
    env_kwargs = TINY | {"plant": "ideal"}
    first = _run("QuadManip-Stance-v0", env_kwargs, jobs, 1, None, cache=cache)
    rows = [json.loads(line) for line in cache.read_text().splitlines()]
    assert [r["result"]["reward"] for r in rows] == [r["reward"] for r in first]
    rows[1]["result"]["reward"] = 123.0  # mark the second: a resumed run must take it from the file
    cache.write_text(json.dumps(rows[0]) + "\n" + json.dumps(rows[1]) + "\n")
    resumed = _run("QuadManip-Stance-v0", env_kwargs, jobs + [("train_like", {}, "spec", None, 10**6 + 2)], 1, None,
                   cache=cache, resume=True)
    assert resumed[0]["reward"] == first[0]["reward"] and resumed[1]["reward"] == 123.0
    assert len(cache.read_text().splitlines()) == 3  # only the new episode was played and appended
    fresh = _run("QuadManip-Stance-v0", env_kwargs, jobs, 1, None, cache=cache)  # no resume: played again
    assert fresh[1]["reward"] == first[1]["reward"]


@pytest.mark.slow  # ~1 min; the grid and the oracle's logic are the unit tests above
def test_headroom_adds_the_grid_and_its_oracle(tmp_path):
    doc = evaluate(EvaluationJob("QuadManip-Trot-v0", episodes=2, out=tmp_path, optuna_budget=0.5, env_kwargs=TINY,
                                 headroom=True, headroom_sobol=4))
    policies = doc["contexts"]["train_like"]["policies"]
    grid = [n for n in policies if n.startswith("grid:")]
    assert "grid:df0.65-fs1.8" in grid and "grid:df0.6-fs1.6" not in grid
    assert {"grid:df0.604-fs1.8", "grid:df0.648-fs1.6"} <= set(grid)  # as the clamp runs them
    gaits = [n for n in grid if n.startswith("grid:df")]
    assert len(gaits) == 15 and len(grid) == 1 + 24 + 60 + 15 + 4
    assert policies["oracle"]["reward_mean"] >= max(policies[n]["reward_mean"] for n in grid) - 1e-12
    text = (tmp_path / "evaluation.md").read_text()
    assert "Headroom: the grid's best vector per episode" in text
    assert text.count("| grid:") == 2  # only its best single vector, in the context table and overall
    rules = {"choice:single", "choice:context", "choice:spec", "choice:spec+push"}
    assert rules <= set(policies) and "What a tuner that observes more of an episode could learn" in text
    assert policies["oracle:switch"]["reward_mean"] >= policies["oracle"]["reward_mean"]
    assert "Switching oracle" in text
    for name in rules:  # each rule plays one grid vector per episode: never better than the oracle
        assert np.isfinite(policies[name]["reward_mean"])
        assert policies[name]["reward_mean"] <= policies["oracle"]["reward_mean"] + 1e-9


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_numpy_export_acts_as_sb3_predicts(algo, tmp_path, make_env):
    """policy.npz's forward pass equals SB3's deterministic predict (with the observation normalisation) to 1e-5
    on 1000 observations around real ones."""
    from agents.export import NumpyPolicy, export_policy

    hyper = SMOKE if algo == "ppo" else {"learning_starts": 16, "batch_size": 16}
    train(TrainJob("QuadManip-Stance-v0", algo=algo, timesteps=48, n_envs=1, seed=4, out=tmp_path, env_kwargs=TINY,
                   hyperparameters=hyper), progress=False)
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    reference, exported = TunerPolicy(tmp_path, env), NumpyPolicy(export_policy(tmp_path))
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    observations = obs + rng.normal(0.0, 1.0, (1000, obs.size)).astype(np.float32) * np.maximum(np.abs(obs), 0.1)
    got = np.array([exported(o) for o in observations])
    want = np.array([reference(o) for o in observations])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert np.ptp(want, axis=0).max() > 1e-3  # the actions vary: the test compares real outputs


def test_the_lookup_table_families_and_the_policy_that_reads_them(make_env):
    from agents.tables import LookupPolicy, families, family_of
    from quadmanip_gym.envs.layout import action_names

    assert set(families(False, (0.0, 0.0))) == {"light", "medium", "heavy"}
    trot = families(True, (0.0, 0.3))
    assert set(trot) == {f"{m}-{g}" for m in ("light", "medium", "heavy") for g in ("in_place", "walking")}
    assert trot["heavy-walking"] == {"spec": {"ee_mass": [5.0, 10.0]}, "command_speed": [0.05, 0.3]}
    env = make_env("QuadManip-Trot-v0", plant="ideal", **TINY).unwrapped
    obs, _ = env.reset(seed=0, options={"spec": {"ee_mass": 0.8}, "command": [0.2, 0.0]})
    assert family_of(obs, trot=True) == "light-walking"
    table = {name: {"best_params": {n: 0.1 * i for n in action_names(trot=True)}} for i, name in enumerate(trot)}
    assert np.allclose(LookupPolicy(env, table)(obs), 0.1 * list(trot).index("light-walking"))


def test_the_push_table_plays_a_steady_pushs_vector_once_the_sensed_force_shows_one(make_env):
    """The table per push class: a real step's sensed force reads steady from the segment after its onset on,
    a chirp's does not while it swings; a family without a steady vector plays its own."""
    from agents.tables import LookupPolicy, families, push_class
    from quadmanip_gym.envs.layout import OBSERVATION, action_names

    table_groups = families(False, (0.0, 0.0), push=True)
    assert set(table_groups) == {"light", "medium", "heavy", "light:steady", "medium:steady", "heavy:steady"}
    assert table_groups["light:steady"] == {"spec": {"ee_mass": [0.4, 1.5]}, "force": {"kinds": ["step", "ramp"]}}
    env = make_env("QuadManip-Stance-v0", plant="ideal", episode_duration=2.0, segment_duration=0.25).unwrapped
    seen = {}
    for kind, force in (("step", {"kind": "step", "magnitude": 30.0, "direction": [1.0, 0.0, 0.0], "onset": 0.3}),
                        ("chirp", {"kind": "chirp", "amplitude": 30.0, "axis": "x", "f0": 2.0, "f1": 3.0,
                                   "duration": 1.5, "onset": 0.3}),
                        ("impulse", {"kind": "impulse", "magnitude": 40.0, "direction": [0.0, 1.0, 0.0],
                                     "onset": 0.6, "duration": 0.1})):
        obs, _ = env.reset(seed=0, options={"spec": {"ee_mass": 0.8}, "force": force})
        classes, pushed = [push_class(obs)], False
        for _ in range(7):
            obs = env.step(np.zeros(6, dtype=np.float32))[0]
            classes.append(push_class(obs, pushed))
            pushed = pushed or classes[-1] is not None
        seen[kind] = classes
    assert seen["step"] == [None, None, "onset"] + ["steady"] * 5  # onset in the second segment
    assert seen["chirp"][:3] == [None, None, "onset"] and set(seen["chirp"][3:7]) == {"varying"}  # it swings
    assert seen["impulse"][:3] == [None] * 3 and seen["impulse"][3] == "onset"  # the impulse's segment,
    assert set(seen["impulse"][4:]) == {"after"}  # then quiet: the memory tells it from before the push
    names = action_names(trot=False)
    table = {key: {"best_params": {n: 0.1 * i for n in names}} for i, key in enumerate(["light", "light:steady",
                                                                                        "medium", "heavy"])}
    policy, steady = LookupPolicy(env, table), obs.copy()
    steady[OBSERVATION.slices["force_mean"]], steady[OBSERVATION.slices["force_std"]] = [0.6, 0.0, 0.0], [0.02, 0, 0]
    assert np.allclose(policy(steady), 0.1) and np.allclose(policy(obs), 0.0)  # light: steady, then chirp
    steady[OBSERVATION.slices["spec"].start + 3] = np.log10(3.0)  # a medium EE: no steady vector of its own
    assert np.allclose(policy(steady), 0.2)
    every = LookupPolicy(env, {key: {"best_params": {n: value for n in names}} for key, value in (
        ("*", 0.0), ("*:varying", 0.5), ("*:after", 0.9))})  # one vector per class for every family
    quiet = obs.copy()
    quiet[OBSERVATION.slices["force_mean"]], quiet[OBSERVATION.slices["force_std"]] = 0.0, 0.0
    varying = quiet.copy()
    varying[OBSERVATION.slices["force_std"]] = [0.5, 0.0, 0.0]
    fresh = quiet.copy()
    fresh[OBSERVATION.slices["time"]] = 0.0
    played = [float(every(o)[0]) for o in (fresh, quiet, varying, varying, quiet, steady, fresh, quiet, varying)]
    assert played == pytest.approx([0.0, 0.0, 0.0, 0.5, 0.9, 0.0, 0.0, 0.0, 0.0])  # onset: no entry; forgotten


@pytest.mark.parametrize("kind, entries", [("family", set()), ("push", {"light:steady", "medium:steady",
                                                                        "heavy:steady"})])
def test_evaluate_plays_the_lookup_table_at_the_optuna_budget(tmp_path, kind, entries):
    doc = evaluate(EvaluationJob("QuadManip-Stance-v0", episodes=1, out=tmp_path, optuna_budget=1.5,
                                 env_kwargs=TINY | {"plant": "ideal"}, lookup=kind))
    assert set(doc["lookup"]["families"]) == {"light", "medium", "heavy"} | entries
    assert doc["lookup"]["budget_simulated_s"] == doc["optuna"]["budget_simulated_s"] == 1.5
    assert "lookup" in doc["contexts"]["train_like"]["policies"]


def test_a_steady_entry_is_tuned_as_its_table_plays_it_starting_at_its_familys_vector(make_env):
    """Its study starts at the family's vector, the spec's gains and each one's one-gain moves to either box edge
    (each once), and a trial plays the family's vector until the push reads steady."""
    from agents.optuna_baseline import TableEntry
    from quadmanip_gym.envs.layout import OBSERVATION, action_names

    env = make_env("QuadManip-Stance-v0", plant="ideal", **TINY).unwrapped
    names = action_names(trot=False)
    family = dict.fromkeys(names, 0.0) | {"base_mass_scale": -1.0}
    entry = TableEntry("light:steady", {f: {"best_params": family} for f in ("light", "medium", "heavy")})
    starts = entry.starts(env)
    spec = dict.fromkeys(names, 0.0)
    moves = [v | {n: edge} for v in (family, spec) for n in names for edge in (-1.0, 1.0)]
    assert starts[:2] == [family, spec] and all(m in starts for m in moves)
    assert len(starts) == len({tuple(s.items()) for s in starts}) == 23  # each once: 2 + 24 moves, 3 the same
    policy = entry.policy(env, dict.fromkeys(names, 0.5))
    obs = env.reset(seed=0, options={"spec": {"ee_mass": 0.8}})[0]
    assert np.allclose(policy(obs), [family[n] for n in names])  # no push yet: the family's vector
    obs[OBSERVATION.slices["force_mean"]] = [0.6, 0.0, 0.0]
    assert np.allclose(policy(obs), 0.5)  # a steady 30 N: the trial's vector
    own = TableEntry("light").starts(env)  # a family's own study (and Optuna's one vector): the spec's gains, moved
    assert own[0] == spec and len(own) == 13 and all(sum(s[n] != 0.0 for n in names) == 1 for s in own[1:])


def test_a_trot_study_starts_at_the_spec_gains_with_gp4_the_suites_reference(make_env):
    from agents.optuna_baseline import SINGLE
    from controllers.gait import PAPER_GAITS
    from quadmanip_gym.envs.layout import GAIN_ACTIONS, to_physical

    env = make_env("QuadManip-Trot-v0", plant="ideal", **TINY).unwrapped
    first = SINGLE.starts(env)[0]
    assert all(first[n] == 0.0 for n in GAIN_ACTIONS)
    gait = tuple(to_physical(env.cfg.actions, n, first[n]) for n in ("duty_factor", "step_frequency"))
    assert np.allclose(gait, PAPER_GAITS["gp4"])


def test_evaluate_refuses_both_the_whole_suite_and_some_contexts(capsys):
    from agents.cli import main

    assert main(["evaluate", "--env", "QuadManip-ForceDisturbance-v0", "--suite", "--contexts", "chirp"]) == 2
    assert "--suite plays every context and --contexts chirp some of them" in capsys.readouterr().err


def test_a_residual_about_the_evaluations_own_table_plays_it_once_and_reports_it_as_its_origin(tmp_path):
    """evaluate's lookup table, a residual trained about it (starting exactly there), then evaluate again on the
    same Optuna journal: the origin's episodes are the lookup's, and no origin row is played or cached."""
    import json

    from agents.origin import read_origin

    kwargs = {"episodes": 1, "optuna_budget": 1.5, "env_kwargs": TINY | {"plant": "ideal"}, "lookup": "family",
              "storage": f"journal:{tmp_path / 'optuna.log'}"}
    first = evaluate(EvaluationJob("QuadManip-Stance-v0", out=tmp_path / "first", **kwargs))
    (tmp_path / "first" / "evaluation.json").write_text(json.dumps(first))
    origin = read_origin(f"{tmp_path / 'first' / 'evaluation.json'}#lookup")
    run = train(TrainJob("QuadManip-Stance-v0", timesteps=32, n_envs=1, seed=0, out=tmp_path / "tuner",
                         env_kwargs=TINY | {"plant": "ideal"}, hyperparameters=SMOKE, action_origin=origin),
                progress=False)
    doc = evaluate(EvaluationJob("QuadManip-Stance-v0", model=run.folder, out=tmp_path / "second", **kwargs))
    policies = doc["contexts"]["train_like"]["policies"]
    assert policies["origin"] == policies["lookup"]
    names = {json.loads(json.loads(line)["key"])[2] for line in (tmp_path / "second" / "episodes.jsonl").open()}
    assert "origin" not in names and {"lookup", "tuner", "spec"} <= names
