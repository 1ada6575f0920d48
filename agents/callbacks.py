"""The training run's SB3 callbacks: the learning curve, checkpoints, the progress bar and a clean stop on
SIGINT/SIGTERM (the callback returns False, so SB3 ends `learn` after the env step in flight)."""

from __future__ import annotations

import csv
import signal
from pathlib import Path
from typing import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback


class LearningCurve(BaseCallback):
    """Counts simulated seconds and appends to `learning_curve.csv`: one row per finished episode (the reward
    and length of SB3's Monitor, the mean render error over its steps)."""

    def __init__(self, folder: Path, simulated: float):
        super().__init__()
        self.simulated = simulated
        self.render_errors: list[float] = []
        self._path, self._file, self._writer = folder / "learning_curve.csv", None, None

    def _on_training_start(self) -> None:
        self._file = open(self._path, "a", newline="")
        self._writer = csv.writer(self._file)
        if self._file.tell() == 0:
            self._writer.writerow(["timesteps", "simulated_s", "episode_reward", "episode_steps", "render_error"])

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.simulated += info.get("segment_seconds", 0.0)
            self.render_errors.append(info.get("render_error", np.nan))
            episode = info.get("episode")  # Monitor's, at an episode's end
            if episode is not None:
                self._writer.writerow([self.num_timesteps, f"{self.simulated:.3f}", f"{episode['r']:.4f}", episode["l"],
                                       f"{np.nanmean(self.render_errors[-episode['l']:]):.4f}"])
        return True

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    _on_training_end = close


class Checkpoint(BaseCallback):
    """Every `every` env steps (and at the end), the whole resumable state in fixed file names (see the
    module docstring). SB3's CheckpointCallback keeps step-numbered snapshots of the model, buffer and
    statistics, but not the RNG streams and the run's settings a resume needs, so `save` does it all."""

    def __init__(self, save: Callable[[float], None], every: int, curve: LearningCurve):
        super().__init__()
        self.save, self.every, self.curve = save, every, curve
        self._since = 0

    def _on_step(self) -> bool:
        self._since += self.training_env.num_envs
        if self._since >= self.every:
            self.curve.flush()
            self.save(self.curve.simulated)
            self._since = 0
        return True


class ProgressBar(BaseCallback):
    """A tqdm bar of env steps with the simulated seconds and the recent render error."""

    def __init__(self, total: int, curve: LearningCurve):
        super().__init__()
        self.total, self.curve, self._bar = total, curve, None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step", desc="train")

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        self._bar.set_postfix(sim=f"{self.curve.simulated:.0f}s", render=f"{np.nanmean(self.curve.render_errors[-50:]):.3f}")
        return True

    def _on_training_end(self) -> None:
        self._bar.close()


class StopOnSignal(BaseCallback):
    """SIGINT and SIGTERM stop training like a callback that returns False: the env step in flight ends, SB3
    returns from `learn`, and the caller saves. SIGINT is caught even where a shell started the run in the
    background (which ignores it). Handlers are set in the main thread only, and restored at the end."""

    def __init__(self):
        super().__init__()
        self.stopped = False
        self._previous: dict = {}

    def _request(self, signum, frame) -> None:
        self.stopped = True

    def _on_training_start(self) -> None:
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._request) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _on_step(self) -> bool:
        return not self.stopped

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    _on_training_end = restore
