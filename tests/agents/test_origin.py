"""A residual tuner (agents.origin): the policy's zero action plays the origin, its box edges stay the env's, and
every player of a checkpoint (the in-memory policy, TunerPolicy, the NumPy export) maps actions the same way."""

import json

import numpy as np
import pytest

from agents.export import NumpyPolicy, TunerPolicy
from agents.jobs import TrainJob
from agents.origin import make_origin, read_origin, to_env
from agents.tables import family_of
from agents.train import train
from quadmanip_gym.envs.layout import action_names
from quadmanip_gym.errors import UserError

TINY = {"episode_duration": 1.0, "segment_duration": 0.5, "settle": 0.2, "trot_warmup": 0.3}
SMOKE = {"n_steps": 16, "batch_size": 16, "n_epochs": 1}
NAMES = action_names(False)
ORIGIN = {"base_mass_scale": -0.8, "ee_mass_scale": 0.6, "ee_damping_ratio_scale": -0.5}


def test_zero_plays_the_origin_and_the_box_edges_stay_the_envs():
    origin = make_origin(ORIGIN, NAMES).vectors[None]
    assert origin.tolist() == [-0.8, 0.0, 0.0, 0.6, 0.0, -0.5]  # unnamed entries: 0, the spec's
    np.testing.assert_array_equal(to_env(np.zeros(6), origin), origin)
    np.testing.assert_allclose(to_env(np.ones(6), origin), 1.0)
    np.testing.assert_allclose(to_env(-np.ones(6), origin), -1.0)
    grid = np.linspace(-1.0, 1.0, 41)
    mapped = np.array([to_env(np.full(6, a), origin) for a in grid])
    assert (np.diff(mapped, axis=0) >= 0).all()  # monotone per entry: no env action is reached twice
    action = grid[:6]
    assert to_env(action, None) is action  # no origin: the action itself


@pytest.mark.parametrize("origin, word", [({"nope": 0.1}, "nope"), ({"ee_mass_scale": 1.5}, "1.5"),
                                          ({"ee_mass_scale": float("nan")}, "nan")])
def test_a_bad_origin_is_refused_naming_it(origin, word):
    with pytest.raises(UserError, match=word):
        make_origin(origin, NAMES)


def test_the_origin_flag_reads_an_object_a_file_or_an_evaluations_optuna_vector(tmp_path):
    assert read_origin(None) is None
    assert read_origin('{"ee_mass_scale": 0.5}') == {"ee_mass_scale": 0.5}
    evaluation = tmp_path / "evaluation.json"
    evaluation.write_text(json.dumps({"optuna": {"best_params": ORIGIN}, "contexts": {}}))
    assert read_origin(str(evaluation)) == ORIGIN
    with pytest.raises(UserError, match="action name"):
        read_origin("[1, 2]")


@pytest.fixture(scope="module")
def residual(tmp_path_factory):
    folder = tmp_path_factory.mktemp("residual")
    return folder, train(TrainJob("QuadManip-Stance-v0", timesteps=32, n_envs=1, seed=1, out=folder, env_kwargs=TINY,
                                  hyperparameters=SMOKE, action_origin=ORIGIN), progress=False)


def test_a_residual_tuner_plays_its_origin_through_every_player(residual, make_env):
    """Trained about an origin, the checkpoint records it; the in-memory policy, TunerPolicy and policy.npz
    agree to 1e-5 and play the mapped action, not the raw one; a resume with another origin is refused."""
    tmp_path, result = residual
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["action_origin"] == dict(zip(NAMES, make_origin(ORIGIN, NAMES).vectors[None].tolist()))
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    tuner, exported = TunerPolicy(tmp_path, env), NumpyPolicy(tmp_path / "policy.npz")
    obs, _ = env.reset(seed=0)
    observations = obs + np.random.default_rng(0).normal(0.0, 0.5, (200, obs.size)).astype(np.float32)
    want = np.array([tuner(o) for o in observations])
    np.testing.assert_allclose([exported(o) for o in observations], want, atol=1e-5)
    np.testing.assert_allclose([result.policy(o) for o in observations], want, atol=1e-5)
    raw = np.array([tuner.model.predict(tuner.normalizer.normalize_obs(o) if tuner.normalizer else o,
                                        deterministic=True)[0] for o in observations])
    np.testing.assert_allclose(want, to_env(raw, tuner.origin.vectors[None]), atol=1e-6)  # the map, not the raw action
    assert np.abs(want - raw).max() > 0.1
    with pytest.raises(UserError, match="contradicts"):
        train(TrainJob("QuadManip-Stance-v0", timesteps=48, out=tmp_path, resume=True,
                       action_origin={"ee_mass_scale": 0.1}), progress=False)


def test_the_evaluation_plays_a_residual_tuners_origin_beside_it(residual, tmp_path):
    """What the residual learned over its start: the origin is a policy row of its own, played as a fixed vector."""
    from agents.evaluate import evaluate
    from agents.jobs import EvaluationJob

    doc = evaluate(EvaluationJob("QuadManip-Stance-v0", model=residual[0], episodes=1, out=tmp_path,
                                 optuna_budget=0.5, env_kwargs=TINY))
    policies = doc["contexts"]["train_like"]["policies"]
    assert {"tuner", "origin", "spec"} <= set(policies)
    assert policies["origin"]["reward_mean"] != policies["spec"]["reward_mean"]  # another vector, really played


def test_train_refuses_a_bad_origin_before_making_any_env(tmp_path):
    with pytest.raises(UserError, match="nope"):
        train(TrainJob("QuadManip-Stance-v0", timesteps=8, out=tmp_path, action_origin={"nope": 0.1}), progress=False)
    assert not (tmp_path / "meta.json").exists()


TABLE = {"families": {"light": {"ee_mass_scale": -0.6}, "medium": {"base_mass_scale": 0.4},
                      "heavy": {"ee_damping_ratio_scale": 0.5}}}


def _with_ee_mass(observation: np.ndarray, kg: float) -> np.ndarray:
    from quadmanip_gym.envs.layout import OBSERVATION

    obs = observation.copy()
    obs[OBSERVATION.slices["spec"].start + 3] = np.log10(kg)  # the spec's EE mass, log10 kg (agents.lookup)
    return obs


def test_a_table_origin_plays_the_vector_of_the_observations_family(make_env):
    """A lookup table as origin: the zero action plays the family's vector, a batch maps row by row."""
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    obs, _ = env.reset(seed=0)
    origin = make_origin(TABLE, NAMES)
    assert origin.is_table and origin.meta() == {"families": {f: dict(zip(NAMES, origin.vectors[f].tolist()))
                                                           for f in ("light", "medium", "heavy")}}
    rows = np.stack([_with_ee_mass(obs, kg) for kg in (0.5, 3.0, 8.0)])
    assert [family_of(o, False) for o in rows] == ["light", "medium", "heavy"]
    played = origin.to_env(np.zeros((3, 6)), rows)
    np.testing.assert_array_equal(played, np.stack([origin.vectors[f] for f in ("light", "medium", "heavy")]))
    np.testing.assert_array_equal(origin.to_env(np.zeros(6), rows[0]), origin.vectors["light"])
    with pytest.raises(UserError, match="has no vector for family 'heavy'"):
        make_origin({"families": {"light": {}}}, NAMES).at(rows[2])


def test_a_push_table_origin_plays_the_steady_vector_under_a_steady_push(make_env):
    from quadmanip_gym.envs.layout import OBSERVATION

    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    obs = _with_ee_mass(env.reset(seed=0)[0], 0.5)
    origin = make_origin({"families": TABLE["families"] | {"light:steady": {"base_mass_scale": -1.0}}}, NAMES)
    steady = obs.copy()
    steady[OBSERVATION.slices["force_mean"]], steady[OBSERVATION.slices["force_std"]] = [0.0, 0.4, 0.0], 0.0
    np.testing.assert_array_equal(origin.to_env(np.zeros(6), steady), origin.vectors["light:steady"])
    np.testing.assert_array_equal(origin.to_env(np.zeros(6), obs), origin.vectors["light"])
    with pytest.raises(UserError, match="light:chirp"):
        make_origin({"families": {"light:chirp": {}}}, NAMES)


def test_a_terrain_table_origin_plays_its_vector_where_the_controller_reads_the_ground(make_env):
    from agents.tables import TERRAIN, LookupPolicy
    from quadmanip_gym.envs.layout import GROUND_MODE, OBSERVATION

    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    obs = _with_ee_mass(env.reset(seed=0)[0], 0.5)
    assert OBSERVATION.read(obs, "ground")[GROUND_MODE] == 0.0  # the flat floor: the flat-floor controller
    origin = make_origin({"families": TABLE["families"] | {TERRAIN: {"base_mass_scale": -1.0}}}, NAMES)
    off_flat = obs.copy()
    off_flat[OBSERVATION.slices["ground"].start + GROUND_MODE] = 1.0  # the controller reads the ground
    np.testing.assert_array_equal(origin.to_env(np.zeros(6), off_flat), origin.vectors[TERRAIN])
    np.testing.assert_array_equal(origin.to_env(np.zeros(6), obs), origin.vectors["light"])
    table = {key: {"best_params": dict(zip(NAMES, v.tolist()))} for key, v in origin.vectors.items()}
    lookup = LookupPolicy(env, table)  # the engineer's table plays the same key
    np.testing.assert_array_equal(lookup(off_flat), origin.vectors[TERRAIN].astype(np.float32))


@pytest.mark.parametrize("table, word", [({"families": {"huge": {}}}, "huge"), ({"families": {}}, "none"),
                                         ({"families": {"light": {"ee_mass_scale": 2.0}}}, "2.0")])
def test_a_bad_table_origin_is_refused_naming_it(table, word):
    with pytest.raises(UserError, match=word):
        make_origin(table, NAMES)


def test_the_origin_flag_reads_an_evaluations_lookup_table(tmp_path):
    evaluation = tmp_path / "evaluation.json"
    families = {f: {"best_params": v, "best_value": -1.0} for f, v in TABLE["families"].items()}
    evaluation.write_text(json.dumps({"optuna": {"best_params": ORIGIN}, "lookup": {"families": families},
                                      "contexts": {}}))
    assert read_origin(f"{evaluation}#lookup") == TABLE
    assert read_origin(f"{evaluation}#optuna") == ORIGIN
    with pytest.raises(UserError, match="'optuna' or 'lookup'"):
        read_origin(f"{evaluation}#best")
    evaluation.write_text(json.dumps({"optuna": {"best_params": ORIGIN}, "contexts": {}}))
    with pytest.raises(UserError, match="no lookup table"):
        read_origin(f"{evaluation}#lookup")
    with pytest.raises(UserError, match="is not one"):  # a suffix on a plain object file
        (tmp_path / "plain.json").write_text(json.dumps(ORIGIN))
        read_origin(f"{tmp_path / 'plain.json'}#lookup")


def test_train_refuses_a_table_without_a_family_of_its_env(tmp_path):
    with pytest.raises(UserError, match=r"no vector for families \['medium', 'heavy'\]"):
        train(TrainJob("QuadManip-Stance-v0", timesteps=8, out=tmp_path, action_origin={"families": {"light": {}}}),
              progress=False)
    assert not (tmp_path / "meta.json").exists()


def test_a_residual_tuner_about_a_table_plays_it_through_every_player(tmp_path, make_env):
    """Trained about a lookup table: every player agrees to 1e-5 on observations of all three families, the
    checkpoint records the table, and the evaluation plays the table itself as the origin row."""
    from agents.evaluate import evaluate
    from agents.jobs import EvaluationJob

    result = train(TrainJob("QuadManip-Stance-v0", timesteps=32, n_envs=1, seed=1, out=tmp_path / "m",
                            env_kwargs=TINY, hyperparameters=SMOKE, action_origin=TABLE), progress=False)
    assert json.loads((tmp_path / "m" / "meta.json").read_text())["action_origin"] == make_origin(TABLE, NAMES).meta()
    env = make_env("QuadManip-Stance-v0", **TINY).unwrapped
    tuner, exported = TunerPolicy(tmp_path / "m", env), NumpyPolicy(tmp_path / "m" / "policy.npz")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    observations = [_with_ee_mass(obs + rng.normal(0.0, 0.3, obs.size).astype(np.float32), kg)
                    for kg in np.geomspace(0.4, 10.0, 60)]
    want = np.array([tuner(o) for o in observations])
    np.testing.assert_allclose([exported(o) for o in observations], want, atol=1e-5)
    np.testing.assert_allclose([result.policy(o) for o in observations], want, atol=1e-5)
    raw = np.array([tuner.model.predict(tuner.normalizer.normalize_obs(o), deterministic=True)[0]
                    for o in observations])
    np.testing.assert_allclose(want, [to_env(r, tuner.origin.at(o)) for r, o in zip(raw, observations)], atol=1e-6)
    doc = evaluate(EvaluationJob("QuadManip-Stance-v0", model=tmp_path / "m", episodes=1, out=tmp_path / "e",
                                 optuna_budget=0.5, env_kwargs=TINY))
    policies = doc["contexts"]["train_like"]["policies"]
    assert {"tuner", "origin", "spec"} <= set(policies)
    assert policies["origin"]["reward_mean"] != policies["spec"]["reward_mean"]  # the table, really played
