"""Env steps per second through vector envs (agents.throughput)."""


def test_vec_env_throughput_has_a_figure_per_env_path_and_size():
    from agents.throughput import vec_env_throughput

    figures = vec_env_throughput(env_ids=("QuadManip-Stance-v0",), n_envs=(1,), steps=1)
    assert set(figures) == {"QuadManip-Stance-v0"}
    assert set(figures["QuadManip-Stance-v0"]) == {"numba", "numpy"}
    assert all(figures["QuadManip-Stance-v0"][path]["1"] > 0 for path in ("numba", "numpy"))


def test_interleaved_throughput_steps_the_vec_envs_in_turns_reversing_each_round():
    from types import SimpleNamespace

    from agents.throughput import interleaved_steps_per_second

    calls = []

    class FakeVecEnv:
        def __init__(self, name, num_envs):
            self.name, self.num_envs = name, num_envs
            self.action_space = SimpleNamespace(shape=(3,))

        def seed(self, seed):
            calls.append((self.name, "seed", seed))

        def reset(self):
            calls.append((self.name, "reset"))

        def step(self, actions):
            assert actions.shape == (self.num_envs, 3) and not actions.any()
            calls.append((self.name, "step"))

    rates = interleaved_steps_per_second({"a": FakeVecEnv("a", 1), "b": FakeVecEnv("b", 2)}, steps=3)
    assert calls[:4] == [("a", "seed", 0), ("a", "reset"), ("b", "seed", 0), ("b", "reset")]
    assert [name for name, *_ in calls[4:]] == ["a", "b", "b", "a", "a", "b"]
    assert set(rates) == {"a", "b"} and all(rate > 0 for rate in rates.values())
