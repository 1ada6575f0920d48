"""Ray rollout workers (the `cluster` extra): the same trajectories as SubprocVecEnv, dead workers restarted."""

import numpy as np
import pytest

ray = pytest.importorskip("ray", reason='Ray is the optional "cluster" extra: pip install -e ".[cluster]"')

from agents.cluster import RayVecEnv, start_ray  # noqa: E402
from agents.common import make_env  # noqa: E402

TINY = {"episode_duration": 0.6, "settle": 0.1, "segment_duration": 0.2}


@pytest.fixture(scope="module")
def local_ray():
    try:
        start_ray(num_cpus=2)
    except Exception as err:  # e.g. no shared memory in a sandbox: say so, never silently
        pytest.skip(f"a local Ray could not start: {err}")
    yield
    ray.shutdown()


def _factories(n):
    return [lambda: make_env("QuadManip-Stance-v0", TINY) for _ in range(n)]


def _rollout(venv, steps=5):
    venv.seed(123)
    obs, rows = venv.reset(), []
    rng = np.random.default_rng(0)
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        obs, rewards, dones, infos = venv.step(actions)
        rows.append((obs.copy(), rewards.copy(), dones.copy()))
    return rows


@pytest.mark.slow  # 22 s; the default suite's Ray evaluation and sweep hold equality and the plumbing
def test_ray_workers_give_the_trajectories_of_subprocesses(local_ray):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    ray_env, subproc = RayVecEnv(_factories(2)), SubprocVecEnv(_factories(2), start_method="spawn")
    try:
        a, b = _rollout(ray_env), _rollout(subproc)
        assert any(d.any() for _, _, d in a)  # an episode ended (auto-reset) within the rollout
        for (obs_a, rew_a, done_a), (obs_b, rew_b, done_b) in zip(a, b):
            np.testing.assert_array_equal(obs_a, obs_b)
            np.testing.assert_array_equal(rew_a, rew_b)
            np.testing.assert_array_equal(done_a, done_b)
        assert ray_env.get_attr("env_id") == subproc.get_attr("env_id")
    finally:
        ray_env.close()
        subproc.close()


@pytest.mark.slow  # 19 s
def test_a_dead_worker_is_restarted_and_its_episode_reported(local_ray):
    venv = RayVecEnv(_factories(1), max_restarts=1)
    try:
        venv.reset()
        action = np.zeros((1, *venv.action_space.shape), dtype=np.float32)
        venv.step(action)
        ray.kill(venv.actors[0], no_restart=False)
        obs, rewards, dones, infos = venv.step(action)
        assert dones[0] and rewards[0] == 0.0 and "died" in infos[0]["lost_episode"]
        assert venv.lost_episodes == [{"env": 0, "reason": infos[0]["lost_episode"]}]
        obs, rewards, dones, infos = venv.step(action)  # the restarted worker goes on
        assert np.isfinite(obs).all() and "lost_episode" not in infos[0]
    finally:
        venv.close()


@pytest.mark.slow  # 48 s here; the trajectory test above holds the same equality at the env level
def test_training_on_ray_workers_learns_what_subprocesses_do(local_ray, tmp_path):
    from agents.jobs import TrainJob
    from agents.train import train

    smoke = {"n_steps": 32, "batch_size": 32, "n_epochs": 1}
    curves = {}
    for ray_address in ("local", None):
        out = tmp_path / str(ray_address)
        result = train(TrainJob("QuadManip-Stance-v0", timesteps=64, n_envs=2, seed=4, out=out, env_kwargs=TINY,
                                hyperparameters=smoke, ray=ray_address), progress=False)
        assert result.timesteps == 64
        curves[ray_address] = (out / "learning_curve.csv").read_text()
    assert curves["local"] == curves[None] and len(curves[None].splitlines()) > 1


def test_an_evaluation_on_ray_equals_the_local_one(local_ray, tmp_path):
    from agents.evaluate import evaluate
    from agents.jobs import EvaluationJob

    kwargs = {"episodes": 1, "optuna_budget": 0.5, "env_kwargs": TINY, "contexts": ("train_like", "vertical_push")}
    local = evaluate(EvaluationJob("QuadManip-Stance-v0", out=tmp_path / "local", **kwargs))
    # One Ray worker for the episodes and one for Optuna (sharing a journal): Optuna samples what it samples
    # in this process (with more workers it samples more, with other seeds).
    on_ray = evaluate(EvaluationJob("QuadManip-Stance-v0", out=tmp_path / "ray", n_jobs=1, ray="local",
                                    storage=f"journal:{tmp_path / 'optuna.log'}", **kwargs))
    assert on_ray["contexts"] == local["contexts"]  # every policy, Optuna's included, on both contexts
    assert set(local["overall"]) == {"spec", "random", "optuna"}


def test_the_scaling_projection_by_hand():
    from agents.throughput import project

    # 0.5 s env steps, 10 ms round trips: N / (0.5 + 0.01 + N 0.005)
    assert project(0.5, 0.01, (8, 100)) == {"8": pytest.approx(8 / 0.55), "100": pytest.approx(100 / 1.01)}


def test_bench_cluster_is_a_flag_of_the_bench_command():
    from agents.cli import build_parser

    args = build_parser().parse_args(["bench", "--cluster", "--env-steps", "3"])
    assert args.cluster and args.env_steps == 3 and args.func.__name__ == "dispatch"
    assert not build_parser().parse_args(["bench"]).cluster


def test_a_sweep_of_two_trials_exports_a_tuner_that_evaluate_accepts(local_ray, tmp_path):
    import json

    from agents.evaluate import evaluate
    from agents.jobs import EvaluationJob, SweepJob
    from agents.sweep import sweep

    doc = sweep(SweepJob("QuadManip-Stance-v0", algo="sac", trials=2, timesteps=64, out=tmp_path, env_kwargs=TINY,
                         probe_every=32, probe_episodes=1))
    saved = json.loads((tmp_path / "sweep.json").read_text())
    assert saved == json.loads(json.dumps(doc)) and len(saved["trials"]) == 2
    for trial in saved["trials"]:
        assert set(trial["config"]) == {"learning_rate", "gamma", "ent_coef", "seed"}
        assert trial["status"] in ("done", "stopped early") and trial["metric"] > 0 and trial["render_err"] > 0
    assert saved["best"]["metric"] == min(t["metric"] for t in saved["trials"])
    report = evaluate(EvaluationJob("QuadManip-Stance-v0", model=saved["best"]["exported"], episodes=1,
                                    out=tmp_path / "eval", optuna_budget=0.5, env_kwargs=TINY))
    assert "tuner" in report["overall"]


@pytest.mark.slow
def test_a_crashed_trial_is_reported_and_a_sweep_resumes(local_ray, tmp_path):
    import json

    import yaml

    from agents.jobs import SweepJob
    from agents.sweep import sweep
    from quadmanip_gym.config import read_yaml

    config = read_yaml("agents")
    # A negative learning rate makes torch's Adam refuse at construction: that trial crashes.
    config["common"]["sweep"] = {"sac": {"learning_rate": {"choice": [-1.0, 3.0e-4]}, "seed": {"randint": [0, 10]}}}
    path = tmp_path / "agents.yaml"
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / "sweep"
    doc = sweep(SweepJob("QuadManip-Stance-v0", algo="sac", trials=3, timesteps=32, out=out, env_kwargs=TINY,
                         config=path, probe_episodes=1))
    statuses = {lr: {t["status"] for t in doc["trials"] if t["config"]["learning_rate"] == lr} for lr in (-1.0, 3.0e-4)}
    assert statuses[-1.0] == {"error"} and statuses[3.0e-4] <= {"done", "stopped early"}, doc["trials"]  # the rest ran
    crashed = next(t for t in doc["trials"] if t["status"] == "error")
    assert crashed["metric"] is None and crashed["error"] == "ValueError: Invalid learning rate: -1.0"
    assert doc["best"]["config"]["learning_rate"] == 3.0e-4
    again = sweep(SweepJob("QuadManip-Stance-v0", algo="sac", trials=3, timesteps=32, out=out, env_kwargs=TINY,
                           config=path, probe_episodes=1, resume=True))
    assert sorted(json.dumps(t["config"], sort_keys=True) for t in again["trials"]) == \
        sorted(json.dumps(t["config"], sort_keys=True) for t in doc["trials"])


def test_a_restored_trial_goes_on_from_its_checkpoint_not_from_step_0(tmp_path):
    # A resumed sweep runs in a new Ray session, whose trial folders start empty: the trial's tuner must come back
    # from its last reported checkpoint (session 34: without it every unfinished trial trained again from step 0),
    # and the trial's next probe point follows the one that checkpoint was reported at.
    import json

    from ray import tune

    from agents.sweep import POINT, next_point, restore_trial

    saved = tmp_path / "checkpoint"
    saved.mkdir()
    (saved / "meta.json").write_text(json.dumps({"num_timesteps": 64}))  # PPO filled a rollout past the point
    (saved / "model.zip").write_bytes(b"weights")
    folder = tmp_path / "trial" / "tuner"
    folder.mkdir(parents=True)
    (folder / "stale.txt").write_text("from another session")
    assert restore_trial(folder, None) == 0 and (folder / "stale.txt").exists()  # a new trial keeps its folder
    assert restore_trial(folder, tune.Checkpoint.from_directory(str(saved))) == 64  # a checkpoint before POINT
    assert sorted(p.name for p in folder.iterdir()) == ["meta.json", "model.zip"]
    assert (folder / "model.zip").read_bytes() == b"weights"
    (saved / POINT).write_text(json.dumps({"timesteps": 58}))
    done = restore_trial(folder, tune.Checkpoint.from_directory(str(saved)))
    assert done == 58 and next_point(done, 58, 59) == 59  # the last point is still probed, though 64 > 59


def test_the_probe_points_are_every_multiple_and_the_end():
    from agents.sweep import next_point

    def points(every, timesteps):
        done, out = 0, []
        while done < timesteps:
            done = next_point(done, every, timesteps)
            out.append(done)
        return out

    assert points(3072, 12288) == [3072, 6144, 9216, 12288]
    assert points(58, 59) == [58, 59] and points(40, 100) == [40, 80, 100] and points(100, 64) == [64]
