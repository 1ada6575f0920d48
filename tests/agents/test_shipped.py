"""A shipped tuner: assembled from a sweep and an evaluation, loaded without torch, refused by another env,
and compared with the spec's gains on a pinned push."""

import json

import numpy as np
import pytest

from agents import shipped
from agents.evaluate import evaluate
from agents.export import TunerPolicy
from agents.jobs import EvaluationJob, TrainJob
from agents.train import train
from quadmanip_gym.envs.factory import make_env
from quadmanip_gym.errors import UserError

TINY = {"episode_duration": 0.6, "settle": 0.1, "trot_warmup": 0.1, "segment_duration": 0.2}
SMOKE = {"n_steps": 32, "batch_size": 32, "n_epochs": 1}
ENV = "QuadManip-Stance-v0"


@pytest.fixture(scope="module")
def shipped_folder(tmp_path_factory):
    """A sweep-shaped folder around a tiny training (its best trial, two trials' result files), its evaluation,
    shipped into a temporary folder."""
    root = tmp_path_factory.mktemp("ship")
    sweep = root / "sweep"
    train(TrainJob(ENV, timesteps=64, n_envs=1, seed=5, out=sweep / "best", env_kwargs=TINY, hyperparameters=SMOKE), progress=False)
    config = {"learning_rate": 3e-4, "seed": 5}
    (sweep / "sweep.json").write_text(json.dumps({"env_id": ENV, "trials": [{"config": config}] * 2,
                                                  "best": {"config": config, "metric": 0.1}}))
    (sweep / "sweep.md").write_text("# Sweep\n")
    for i, seconds in enumerate((12.5, 30.0)):
        trial = sweep / "tune" / f"trial{i}"
        trial.mkdir(parents=True)
        (trial / "result.json").write_text(json.dumps({"time_total_s": 1.0}) + "\n" +
                                           json.dumps({"time_total_s": seconds}) + "\n")
    evaluate(EvaluationJob(ENV, model=sweep / "best", episodes=1, out=root / "eval", optuna_budget=0.5,
                           env_kwargs=TINY))
    return shipped.ship(sweep, root / "eval", "quadmanip sweep --env QuadManip-Stance-v0", dest=root / "tuners" / ENV)


def test_a_shipped_folder_holds_the_policy_its_reports_and_how_it_was_made(shipped_folder):
    for name in shipped.CHECKPOINT_FILES + shipped.REPORT_FILES + ("meta.json", "README.md", "learning_curve.png"):
        assert (shipped_folder / name).is_file(), name
    meta = json.loads((shipped_folder / "meta.json").read_text())
    assert meta["made"]["sweep_wall_s"] == pytest.approx(42.5)  # each trial's last figure, summed
    assert meta["made"]["command"] in (shipped_folder / "README.md").read_text()
    assert set(meta["plant_ranges"]) and meta["action_ranges"] and meta["shield"]
    assert sum(p.stat().st_size for p in shipped_folder.iterdir()) <= shipped.MAX_BYTES


def test_the_numpy_policy_acts_as_sb3_and_another_env_refuses_it(shipped_folder):
    env = make_env(ENV, **TINY)
    other = make_env("QuadManip-ForceDisturbance-v0", **TINY)
    try:
        policy, reference = shipped.load(shipped_folder, env), TunerPolicy(shipped_folder, env)
        obs, _ = env.reset(seed=0)
        for _ in range(3):
            np.testing.assert_allclose(policy(obs), reference(obs), rtol=0, atol=1e-5)
            obs, *_ = env.step(policy(obs))
        with pytest.raises(UserError, match="trained on QuadManip-Stance-v0"):
            shipped.load(shipped_folder, other)
    finally:
        env.close()
        other.close()


def test_the_comparison_plays_the_same_pinned_episode_with_both_policies(shipped_folder, tmp_path):
    options = {"force": {"kind": "step", "magnitude": 30.0, "direction": [1, 0, 0], "onset": 0.2}}
    doc = shipped.compare_on_push(ENV, shipped_folder, options=options, env_kwargs=TINY)
    assert set(doc) == {"spec", "tuner"}
    for row in doc.values():
        assert row["summary"]["steps"] == len(row["segments"]) == 3 and not row["summary"]["fell"]
        assert all(np.isfinite(x["render_ee"]) for x in row["segments"])
    spec_gains = {k: x["parameters"]["ee_mass"] for k in doc for x in doc[k]["segments"][:1]}
    assert spec_gains["spec"] != spec_gains["tuner"]  # the tuner commands its own gains
    text = shipped.comparison_table(ENV, doc)
    assert "spec" in text and "tuner" in text
    assert shipped.comparison_figure(ENV, doc, tmp_path / "c.png").stat().st_size > 0


def test_the_demo_says_when_no_tuner_ships(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shipped, "SHIPPED", tmp_path / "none")
    assert shipped.demo_comparison(tmp_path) == []
    assert "no tuner ships" in capsys.readouterr().out


def test_shipping_from_a_folder_that_is_not_a_sweep_is_one_clear_error(tmp_path, capsys):
    from agents.cli import main

    assert main(["ship", "--sweep", str(tmp_path / "nope"), "--evaluation", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cannot ship: missing" in err and "sweep.json" in err and "Traceback" not in err


@pytest.mark.parametrize("env_id", [p.name for p in sorted(shipped.SHIPPED.glob("QuadManip-*")) if p.is_dir()])
def test_every_shipped_tuner_plays_numpy_equal_to_sb3_on_a_thousand_observations(env_id):
    """The repository's own tuners: policy.npz's deterministic action equals SB3's predict (through the
    checkpoint's normalisation and action origin) to 1e-5 on 1000 observations of its env, and stays in the box."""
    env = make_env(env_id)
    try:
        folder = shipped.folder_of(env_id)
        numpy_policy, sb3 = shipped.load(folder, env), TunerPolicy(folder, env)
        rng = np.random.default_rng(0)
        observations = []
        obs, _ = env.reset(seed=0)
        for k in range(4):  # real observations (before and after a push), then spread around them
            observations.append(obs)
            obs, *_ = env.step(numpy_policy(obs))
        observations += [observations[k % 4] + rng.normal(0.0, 0.3, obs.size).astype(np.float32) for k in range(996)]
        want = np.array([sb3(o) for o in observations])
        np.testing.assert_allclose([numpy_policy(o) for o in observations], want, atol=1e-5)
        assert np.all(np.abs(want) <= 1.0)
    finally:
        env.close()
