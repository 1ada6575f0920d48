"""The headroom's out-of-sample choice rules (agents.headroom.observable_choice) and the features they read."""

import json

import numpy as np
import pytest

from agents.headroom import episode_features, observable_choice


def _cost(costs, features=None, k=5):
    return costs[np.arange(len(costs)), observable_choice(costs, features, k)]


def test_a_rule_that_sees_what_decides_the_best_vector_takes_all_the_headroom_and_one_that_does_not_takes_none():
    """Two kinds of episode, each best with its own vector: a nearest-neighbour rule on the feature that tells
    them apart picks every episode's best; the best single vector (no features) picks one vector for all."""
    rng = np.random.default_rng(0)
    kind = np.repeat([0.0, 1.0], 10)
    costs = np.where(kind[:, None] == np.array([0.0, 1.0]), 1.0, 2.0) + rng.uniform(0, 0.01, (20, 2))
    oracle = costs.min(axis=1)
    informed = _cost(costs, kind[:, None], k=3)
    np.testing.assert_allclose(informed, oracle)
    blind = _cost(costs)
    assert blind.mean() > oracle.mean() + 0.4  # half the episodes get the other kind's vector
    noise = _cost(costs, rng.normal(size=(20, 1)), k=3)  # a feature unrelated to the best vector
    assert noise.mean() > oracle.mean() + 0.2


def test_the_choice_never_reads_the_episode_it_scores():
    """Leave one out: an episode whose own cost alone would make a vector best is scored on the others' choice."""
    costs = np.array([[0.0, 5.0], [2.0, 1.0], [2.0, 1.0]])
    np.testing.assert_allclose(_cost(costs), [5.0, 2.0, 2.0])  # never its own best
    with pytest.raises(ValueError, match="at least 2 episodes"):
        observable_choice(costs[:1])


def test_the_choice_never_reads_an_episode_of_the_same_group():
    """Episode i of every context is played on the same seed: a twin (same group) whose costs would point at the
    episode's own best vector is not read; without groups it is."""
    costs = np.array([[0.0, 5.0], [0.0, 5.0], [2.0, 1.0], [2.0, 1.0]])
    twins = np.array([0, 0, 1, 2])
    np.testing.assert_allclose(_cost(costs, np.array([[0.0], [0.0], [1.0], [1.0]]), k=1), [0.0, 0.0, 1.0, 1.0])
    grouped = costs[np.arange(4), observable_choice(costs, np.array([[0.0], [0.0], [1.0], [1.0]]), 1, twins)]
    np.testing.assert_allclose(grouped, [5.0, 5.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="at least 2 episodes"):
        observable_choice(costs, groups=np.zeros(4))


def test_the_pooled_rules_need_two_seeds_and_then_pick_from_the_other_seed():
    """observable_rows pools the contexts' episodes; episode i of every context is seed i, so one seed in two
    contexts gives nothing to choose from, and with two seeds each episode is scored on the other seed's choice."""
    from agents.headroom import observable_rows
    from agents.suite_report import CHOICE, GRID

    spec = {"base_mass": 92.0, "base_stiffness": 1000.0, "base_damping_ratio": 1.0, "ee_mass": 4.0,
            "ee_stiffness": 500.0, "ee_damping_ratio": 1.0}
    info = {"spec": spec, "force_profile": {"kind": "step", "magnitude": 40.0, "direction": [1.0, 0.0, 0.0],
                                            "onset": 1.0}}
    row = lambda cost: {"reward": -cost}  # noqa: E731
    # seed 0 is best with vector a, seed 1 with b, in both contexts
    by = {c: {f"{GRID}a": [row(1.0), row(3.0)], f"{GRID}b": [row(2.0), row(1.5)]} for c in ("x", "y")}
    one_seed = observable_rows({c: {n: r[:1] for n, r in v.items()} for c, v in by.items()},
                               {"x": [info], "y": [info]})
    assert one_seed == {"x": {}, "y": {}}
    rows = observable_rows(by, {"x": [info, info], "y": [info, info]})
    # seed 0 reads only seed 1's episodes (b best there): 2.0; seed 1 reads seed 0's (a): 3.0
    assert [r["reward"] for r in rows["x"][f"{CHOICE}single"]] == [-2.0, -3.0]


def test_features_of_a_directed_push_and_of_a_chirp():
    spec = {"base_mass": 92.0, "base_stiffness": 1000.0, "base_damping_ratio": 1.0, "ee_mass": 4.0,
            "ee_stiffness": 500.0, "ee_damping_ratio": 1.0}
    step = {"spec": spec, "force_profile": {"kind": "step", "magnitude": 40.0, "direction": [0.0, 2.0, 0.0],
                                            "onset": 1.0}}
    chirp = {"spec": spec, "force_profile": {"kind": "chirp", "amplitude": 30.0, "axis": "z", "onset": 0.5}}
    np.testing.assert_allclose(episode_features(step, push=False), np.log(list(spec.values())))
    np.testing.assert_allclose(episode_features(step, push=True)[6:], [1, 0, 0, 0, 40, 0, 1, 0, 1.0])
    np.testing.assert_allclose(episode_features(chirp, push=True)[6:], [0, 0, 0, 1, 30, 0, 0, 1, 0.5])


def test_a_tuners_cached_episodes_are_found_from_another_folder_and_not_after_it_changed(tmp_path):
    import json

    from agents.episode_cache import job_key, stored_key, tuner_digest

    def tuner(folder, content):
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "model.zip").write_bytes(content)
        return str(folder)

    shipped = "agents/tuners/QuadManip-ForceDisturbance-v0"
    here = ("train_like", {}, "tuner", tuner(tmp_path / "a" / shipped, b"one"), 1000000)
    there = ("train_like", {}, "tuner", tuner(tmp_path / "b" / shipped, b"one"), 1000000)
    assert job_key(here) == job_key(there)
    assert stored_key(job_key(here)) == job_key(here)  # a row read back finds its job
    assert job_key(here) != job_key(here[:4] + (1000001,))
    new = ("train_like", {}, "tuner", tuner(tmp_path / "c" / shipped, b"two"), 1000000)
    assert job_key(new) != job_key(here)  # a new tuner shipped in its place plays again
    old = job_key(there)
    tuner(tmp_path / "b" / shipped, b"one, retrained")
    assert job_key(there) != old  # the same folder rewritten (in the same process)
    (tmp_path / "b" / shipped / "meta.json").write_text(json.dumps({"action_origin": {"ee_mass_scale": 0.1}}))
    assert job_key(there) != job_key(("train_like", {}, "tuner", tuner(tmp_path / "d" / shipped, b"one, retrained"),
                                      1000000))  # the same weights about another origin
    trained = ("train_like", {}, "tuner", tuner(tmp_path / "out" / "best", b"one"), 1000000)
    assert job_key(trained) == job_key(here)  # a sweep's best, then shipped: the same episodes
    folder_and_content = json.dumps(["train_like", {}, "tuner", f"/a@b/{shipped}@{tuner_digest(here[3])}", 1000000])
    assert stored_key(folder_and_content) == job_key(here)
    # a row written before tuners were keyed by content names no content: played again, other rows kept
    assert stored_key(json.dumps(["train_like", {}, "tuner", shipped, 1000000])) is None
    spec_row = json.dumps(["train_like", {}, "spec", None, 1000000])
    assert stored_key(spec_row) == job_key(("train_like", {}, "spec", None, 1000000))



def test_a_cache_played_in_another_env_config_is_not_resumed(tmp_path):
    """Another action box maps the same action values (the rows' keys) to other gains: its rows are refused."""
    from agents.episode_cache import check_config
    from quadmanip_gym.envs.factory import env_config
    from quadmanip_gym.errors import UserError

    cache = tmp_path / "episodes.jsonl"
    narrow = env_config("QuadManip-ForceDisturbance-v0", {}).model_dump(mode="json")
    wide = env_config("QuadManip-ForceDisturbance-v0", {"actions": {"ee_mass_scale": [0.4, 2.5]}})
    wide = wide.model_dump(mode="json")
    check_config(cache, narrow, resume=True)  # first use: recorded
    check_config(cache, narrow, resume=True)
    with pytest.raises(UserError, match=r"another env config \(differing: actions"):
        check_config(cache, wide, resume=True)
    check_config(cache, wide, resume=False)  # a fresh evaluation into the folder records its own
    with pytest.raises(UserError, match="differing: actions"):
        check_config(cache, narrow, resume=True)
    older = {k: v for k, v in narrow.items() if k != "terrain_share"}  # recorded before the setting existed
    older["reward"] = {k: v for k, v in narrow["reward"].items() if k != "speed_limit"}  # a nested one too
    cache.with_name(cache.name + ".env.json").write_text(json.dumps(older))
    check_config(cache, narrow, resume=True)  # played at its default
    with pytest.raises(UserError, match="differing: terrain_share"):
        check_config(cache, narrow | {"terrain_share": 0.5}, resume=True)
    cache.with_name(cache.name + ".env.json").write_text(json.dumps(older))
    with pytest.raises(UserError, match="differing: reward"):
        check_config(cache, narrow | {"reward": narrow["reward"] | {"speed_limit": 1.0}}, resume=True)


def test_a_cache_played_with_other_controller_settings_is_not_resumed(tmp_path):
    """The controller's settings (configs/controller.yaml, not the env config) are recorded too: a cache played with
    another swing over terrain is refused; one recorded before they were is taken as today's, with a warning."""
    from agents.episode_cache import check_config, played_config
    from quadmanip_gym.errors import UserError

    cache, record = tmp_path / "episodes.jsonl", tmp_path / "episodes.jsonl.env.json"
    today = played_config("QuadManip-Trot-v0")
    placement = today["controller_params"]["terrain_foot_placement"]
    assert placement["swing_height_max"] == 0.11 and today["controller"] == {"speed_limit_horizon": 0.005}
    lower = played_config("QuadManip-Trot-v0", {"controller_overrides": {"terrain_foot_placement": {
        **placement, "swing_height_max": 0.14}}})
    check_config(cache, today, resume=True)
    with pytest.raises(UserError, match="differing: controller_params"):
        check_config(cache, lower, resume=True)
    record.write_text(json.dumps({k: v for k, v in today.items() if k != "controller_params"}))
    with pytest.warns(UserWarning, match="does not record the controller's settings"):
        check_config(cache, lower, resume=True)
    older = json.loads(json.dumps(today))  # recorded before the adaptive apex's settings existed (session 33) ...
    for section in ("foot_placement", "terrain_foot_placement"):
        del older["controller_params"][section]["swing_height_gain"], older["controller_params"][section][
            "swing_height_max"]
    record.write_text(json.dumps(older))
    with pytest.raises(UserError, match="differing: controller_params"):  # ... is today's where at their defaults
        check_config(cache, today, resume=True)  # (the flat trot's), not where the terrain trot's differ
    older["controller_params"]["terrain_foot_placement"] = {
        k: v for k, v in placement.items() if k not in ("swing_height_gain", "swing_height_max")} | {"swing_height": 0.08}
    record.write_text(json.dumps(older))
    today["controller_params"]["terrain_foot_placement"] |= {"swing_height_gain": 0.0, "swing_height_max": 0.3}
    check_config(cache, today, resume=True)


def test_the_shipped_tuner_is_left_out_of_an_evaluation_on_another_box_and_a_given_one_is_refused(capsys):
    from agents.evaluate import _policies
    from agents.shipped import SHIPPED
    from quadmanip_gym.errors import UserError

    env_id, wide = "QuadManip-ForceDisturbance-v0", {"actions": {"ee_mass_scale": [0.4, 2.5]}}
    folder = SHIPPED / env_id
    meta, specs = _policies(env_id, folder, {}, False, 0, shipped=True)
    assert meta is not None and "tuner" in specs
    meta, specs = _policies(env_id, folder, wide, False, 0, shipped=True)
    assert meta is None and "tuner" not in specs and {"spec", "random"} <= set(specs)
    assert "does not fit this env" in capsys.readouterr().out
    with pytest.raises(UserError, match="action ranges"):
        _policies(env_id, folder, wide, False, 0, shipped=False)


def test_a_residual_about_the_evaluations_own_table_does_not_play_its_origin_twice():
    from agents.evaluate import _origin_is_lookup

    table = {"light": {"best_params": {"ee_mass_scale": -0.3}, "best_value": -20.0, "trials": 3},
             "heavy": {"best_params": {"ee_mass_scale": 0.2}, "best_value": -30.0, "trials": 3}}
    origin = {"families": {"light": {"ee_mass_scale": -0.3}, "heavy": {"ee_mass_scale": 0.2}}}
    assert _origin_is_lookup({"origin": origin, "lookup": table})
    assert not _origin_is_lookup({"origin": {"families": {"light": {"ee_mass_scale": -0.3}}}, "lookup": table})
    assert not _origin_is_lookup({"origin": {"ee_mass_scale": -0.3}, "lookup": table})  # one vector, not a table
    assert not _origin_is_lookup({"origin": origin})  # no lookup evaluated


def _rows(rewards):
    return [{"reward": r} for r in rewards]


def test_the_switching_oracle_pairs_each_episodes_best_vectors_and_keeps_its_oracle_where_no_pair_beats_it():
    from agents.headroom import switch_jobs, switch_oracle
    from agents.suite_report import SWITCH_FIRST, SWITCH_THEN

    names = [f"grid:v{k}" for k in range(10)]
    by = {"c": {name: _rows([-k, k]) for k, name in enumerate(names)}}  # episode 0: v0 best; episode 1: v9 best
    by["c"]["oracle"] = [by["c"]["grid:v0"][0], by["c"]["grid:v9"][1]]
    specs = {name: {"x": float(k)} for k, name in enumerate(names)}
    jobs = switch_jobs(by, specs, {"c": {}}, [7, 8])
    pairs = SWITCH_FIRST * SWITCH_THEN - SWITCH_FIRST  # a vector kept throughout is the grid's own row
    assert len(jobs) == 2 * pairs
    first = {job[3]["first"]["x"] for job in jobs if job[4] == 7}
    then = {job[3]["then"]["x"] for job in jobs if job[4] == 8}
    assert first == set(range(SWITCH_FIRST)) and then == set(range(9, 9 - SWITCH_THEN, -1))
    assert all(job[2] == f"switch:grid:v{job[3]['first']['x']:g}>grid:v{job[3]['then']['x']:g}" for job in jobs)
    results = [{"reward": 50.0 if k == pairs + 3 else -100.0} for k in range(len(jobs))]  # a pair of episode 1
    best = switch_oracle(by, jobs, results, [7, 8])["c"]
    assert best[0] is by["c"]["oracle"][0] and best[1]["reward"] == 50.0


def test_a_switch_policy_plays_its_first_vector_until_the_push_and_its_second_from_the_first_step_after_it():
    from agents.headroom import SwitchPolicy
    from quadmanip_gym.envs.factory import make_env

    env = make_env("QuadManip-Stance-v0", episode_duration=1.0, settle=0.1, segment_duration=0.2)
    try:
        obs, _ = env.reset(seed=0, options={"force": {"kind": "step", "magnitude": 20.0, "direction": [1, 0, 0],
                                                      "onset": 0.5}})
        policy = SwitchPolicy(env, {"first": {k: -0.5 for k in _names(env)}, "then": {k: 0.5 for k in _names(env)}})
        seen = []
        for _ in range(5):
            start = env.loop.time
            action = policy(obs)
            seen.append((start, float(action[0])))
            obs, *_ = env.step(action)
        assert [a for _, a in seen] == [-0.5 if t < 0.5 - 1e-9 else 0.5 for t, _ in seen]
        assert {a for _, a in seen} == {-0.5, 0.5}
    finally:
        env.close()


def _names(env):
    from quadmanip_gym.envs.layout import action_names

    return action_names(env.trot)


def test_a_switch_pair_played_in_two_contexts_reads_each_contexts_own_clock():
    """The evaluation's workers keep a policy per context: a pair first built in one context (whose env then sits
    at its episode's end, past its push) switches at the other context's own push, as when played alone."""
    from agents.evaluate import _run
    from quadmanip_gym.envs.layout import action_names

    tiny = {"episode_duration": 1.0, "settle": 0.1, "segment_duration": 0.2, "plant": "ideal"}
    names = action_names(trot=False)
    pair = {"first": dict.fromkeys(names, -0.8), "then": dict.fromkeys(names, 0.8)}
    late = ("late", {"force": {"kinds": ["step"], "onset": [0.7, 0.7]}}, "switch:a>b", pair, 3)
    early = ("early", {"force": {"kinds": ["step"], "onset": [0.1, 0.1]}}, "switch:a>b", pair, 3)
    alone = _run("QuadManip-Stance-v0", tiny, [late], 1, None)[0]
    after_another = _run("QuadManip-Stance-v0", tiny, [early, late], 1, None)[1]
    assert after_another["reward"] == alone["reward"]
