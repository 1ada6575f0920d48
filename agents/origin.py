"""A residual tuner: the policy's action box centred on a tuned single vector, the *origin* (e.g. Optuna's
best), so that the policy's zero action plays that vector and training learns per-context corrections to it.

`to_env(action, origin)` maps a policy action in [-1, 1] onto the env's, piecewise linear per entry: 0 goes
to the origin and -1 and +1 stay the box's edges, so every env action is still reachable. Training wraps its
vector env in `agents.train.VecActionOrigin`; the checkpoint's meta records the origin by action name
(`meta["action_origin"]`), and every policy that plays a checkpoint (agents.evaluate.TunerPolicy,
agents.export.NumpyPolicy, the in-memory policy of agents.train) maps its actions through it. Without an
origin (None) the policy's action is the env's, as before. NumPy only: a shipped tuner plays without torch.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from quadmanip_gym.errors import UserError


def origin_vector(origin: dict[str, float] | None, names: list[str]) -> np.ndarray | None:
    """The origin as an array in the env's action order (an entry it does not name: 0, the spec's), or None.
    Refuses an unknown action name, or a value that is not finite and in [-1, 1], naming it."""
    if origin is None:
        return None
    unknown = sorted(set(origin) - set(names))
    if unknown:
        raise UserError(f"action origin names {unknown}, which are not actions of this env ({', '.join(names)})")
    for name, value in origin.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and -1.0 <= value <= 1.0):
            raise UserError(f"action origin {name} = {value!r}: an origin entry is an env action, in [-1, 1]")
    return np.array([float(origin.get(name, 0.0)) for name in names])


def to_env(action: np.ndarray, origin: np.ndarray | None) -> np.ndarray:
    """The env action of a policy action (see the module docstring); the action itself without an origin."""
    if origin is None:
        return action
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    return np.where(a >= 0.0, origin + a * (1.0 - origin), origin + a * (1.0 + origin))


def read_origin(text: str | None) -> dict[str, float] | None:
    """`--action-origin`: a JSON object of action name -> value, a JSON file holding one, or an evaluation.json
    (agents.evaluate) whose Optuna vector (`optuna.best_params`) becomes the origin. None: no origin."""
    if not text:
        return None
    path = Path(text)
    try:
        value = json.loads(path.read_text() if path.is_file() else text)
    except json.JSONDecodeError as err:
        raise UserError(f"--action-origin is neither a JSON object nor a JSON file ({err}): {text!r}") from None
    if isinstance(value, dict) and "optuna" in value:
        value = value["optuna"].get("best_params")
    if not isinstance(value, dict):
        raise UserError(f"--action-origin must give an object of action name -> value, got {text!r}")
    return value
