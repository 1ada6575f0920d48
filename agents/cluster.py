"""Past one machine: SB3 rollout workers as Ray actors (`pip install -e ".[cluster]"`).

`RayVecEnv` is SB3's `VecEnv` over one Ray actor per env, on any machine of a Ray cluster (or a local Ray
started on demand), with the step semantics of `SubprocVecEnv`: the same seeds give the same trajectories.
An actor that dies is restarted by Ray (`max_restarts`); the episode it was in is lost, and that is reported:
the step returns `done` for that env with `info["lost_episode"]` (the reason) and a reward of 0, and
`RayVecEnv.lost_episodes` lists every loss. Actors receive env factories pickled by Ray (cloudpickle): run
them only on a cluster you trust, as with checkpoints.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.subproc_vec_env import _stack_obs

from quadmanip_gym.errors import UserError, require


def start_ray(address: str | None = None, num_cpus: int | None = None) -> None:
    """Connect to the Ray cluster at `address` ("auto": the one `ray start` runs here), or start a local Ray
    (without a dashboard, `num_cpus` of this machine's cores) when `address` is None. Idempotent."""
    ray = require("ray", "cluster", "Ray (--ray, sweep, bench --cluster)")
    if ray.is_initialized():
        return
    if address is None:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)


def worker_pool(n_jobs: int, ray: str | None = None, initializer=None, initargs: tuple = ()):
    """A Pool of `n_jobs` workers: spawned processes, or with `ray` ("local" or a cluster's address) Ray actors
    behind the same interface (Ray's `ray.util.multiprocessing.Pool`), on any machine of the cluster."""
    if ray is None:
        import multiprocessing as mp

        return mp.get_context("spawn").Pool(n_jobs, initializer=initializer, initargs=initargs)
    start_ray(None if ray == "local" else ray)
    from ray.util.multiprocessing import Pool

    return Pool(n_jobs, initializer=initializer, initargs=initargs)


class EnvWorker:
    """One env in a Ray actor: SubprocVecEnv's worker loop as methods (auto-reset at an episode's end)."""

    def __init__(self, env_fn: Callable[[], gym.Env]):
        from stable_baselines3.common.vec_env.patch_gym import _patch_env

        self.env = _patch_env(env_fn())

    def spaces(self) -> tuple[gym.Space, gym.Space]:
        return self.env.observation_space, self.env.action_space

    def reset(self, seed: int | None, options: dict | None) -> tuple[Any, dict]:
        return self.env.reset(seed=seed, **({"options": options} if options else {}))

    def step(self, action) -> tuple:
        observation, reward, terminated, truncated, info = self.env.step(action)
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info = {}
        if done:
            info["terminal_observation"] = observation
            observation, reset_info = self.env.reset()
        return observation, reward, done, info, reset_info

    def call(self, name: str, args: tuple, kwargs: dict) -> Any:
        return self.env.get_wrapper_attr(name)(*args, **kwargs)

    def get_attr(self, name: str) -> Any:
        return self.env.get_wrapper_attr(name)

    def set_attr(self, name: str, value: Any) -> None:
        setattr(self.env, name, value)

    def is_wrapped(self, wrapper_class: type) -> bool:
        from stable_baselines3.common.env_util import is_wrapped

        return is_wrapped(self.env, wrapper_class)

    def close(self) -> None:
        self.env.close()

    def timed_step(self, action) -> float:
        """Wall seconds of one `step` inside the worker (the scaling bench's env time)."""
        import time

        start = time.perf_counter()
        self.step(action)
        return time.perf_counter() - start

    def ping(self, payload):
        """Return `payload` (the scaling bench's round trip)."""
        return payload


class RayVecEnv(VecEnv):
    """SB3's VecEnv over Ray actors (one per env factory). See the module docstring.

    Args:
        env_fns: env factories, one per worker (picklable by Ray).
        address: a Ray cluster's address, or None for a local Ray (started if none runs).
        max_restarts: how often Ray may restart each dead actor.
        num_cpus: the local Ray's cores (ignored with an address).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], address: str | None = None, max_restarts: int = 3,
                 num_cpus: int | None = None):
        ray = require("ray", "cluster", "Ray (--ray, sweep, bench --cluster)")
        if max_restarts < 0:
            raise UserError(f"max_restarts must be >= 0, got {max_restarts}")
        start_ray(address, num_cpus)
        actor = ray.remote(num_cpus=1, max_restarts=max_restarts, max_task_retries=0)(EnvWorker)
        self._ray = ray
        self.actors = [actor.remote(fn) for fn in env_fns]
        self.lost_episodes: list[dict] = []  # {"env": index, "reason": text}, in the order they happened
        self._pending: list | None = None
        self._last_obs: list = [None] * len(env_fns)
        observation_space, action_space = ray.get(self.actors[0].spaces.remote())
        super().__init__(len(env_fns), observation_space, action_space)

    # ----- stepping -----

    def reset(self):
        refs = [a.reset.remote(self._seeds[i], self._options[i]) for i, a in enumerate(self.actors)]
        obs, self.reset_infos = zip(*self._ray.get(refs))
        self._last_obs = list(obs)
        self._reset_seeds()
        self._reset_options()
        return self._stack(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [a.step.remote(action) for a, action in zip(self.actors, actions)]

    def step_wait(self):
        results = []
        for i, ref in enumerate(self._pending):
            try:
                results.append(self._ray.get(ref))
            except self._ray.exceptions.RayActorError as err:
                results.append(self._lost(i, err))
        self._pending = None
        obs, rewards, dones, infos, self.reset_infos = zip(*results)
        self._last_obs = list(obs)
        return self._stack(obs), np.stack(rewards), np.stack(dones), infos

    def _lost(self, index: int, err: Exception) -> tuple:
        """A dead actor's step: Ray restarts it; its episode ends here (reward 0), reported, and the restarted
        env starts a new one."""
        reason = f"worker {index} died: {type(err).__name__}"
        self.lost_episodes.append({"env": index, "reason": reason})
        obs, reset_info = self._when_back(index, lambda actor: actor.reset.remote(None, None))
        info = {"lost_episode": reason, "terminal_observation": self._last_obs[index], "TimeLimit.truncated": True}
        return obs, 0.0, True, info, reset_info

    def _when_back(self, index: int, call, timeout: float = 120.0):
        """`call(actor)`'s result once Ray has restarted the actor (it refuses calls while it restarts)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return self._ray.get(call(self.actors[index]))
            except self._ray.exceptions.ActorUnavailableError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def _stack(self, obs):
        return _stack_obs(list(obs), self.observation_space)

    def close(self) -> None:
        if not self.actors:
            return
        self._ray.get([a.close.remote() for a in self.actors])
        for a in self.actors:
            self._ray.kill(a, no_restart=True)
        self.actors = []

    # ----- the rest of SB3's VecEnv interface -----

    def _targets(self, indices) -> list:
        return [self.actors[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list:
        return self._ray.get([a.get_attr.remote(attr_name) for a in self._targets(indices)])

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self._ray.get([a.set_attr.remote(attr_name, value) for a in self._targets(indices)])

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return self._ray.get([a.call.remote(method_name, method_args, method_kwargs) for a in self._targets(indices)])

    def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
        return self._ray.get([a.is_wrapped.remote(wrapper_class) for a in self._targets(indices)])

    def get_images(self):
        return self.env_method("render")
