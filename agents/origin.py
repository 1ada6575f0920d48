"""A residual tuner: the policy's action box centred on a tuned baseline, the *origin*, so that the policy's zero
action plays the baseline and training learns per-context corrections to it.

The origin is one env action for every observation (e.g. Optuna's best single vector), or a lookup table's
vector of the observation's context family (agents.lookup: the spec's EE mass, and in trot walking or not;
a `terrain` vector where the controller reads the ground from its feet, agents.tables), so a residual tuner
starts where the engineer's table is and can only learn what the table leaves.

`to_env(action, origin)` maps a policy action in [-1, 1] onto the env's, piecewise linear per entry: 0 goes
to the origin and -1 and +1 stay the box's edges, so every env action is still reachable. Training wraps its
vector env in `agents.train.VecActionOrigin`; the checkpoint's meta records the origin by action name
(`meta["action_origin"]`: {name: value}, or {"families": {family: {name: value}}} for a table), and every
policy that plays a checkpoint (agents.export.TunerPolicy and NumpyPolicy, the in-memory policy
of agents.train) maps its actions through it. Without an origin (None) the policy's action is the env's, as
before. NumPy only: a shipped tuner plays without torch.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agents.tables import TERRAIN, family_names, table_key
from quadmanip_gym.errors import UserError

FAMILIES = "families"  # the meta key of a table origin


class Origin:
    """Where a residual policy's zero action goes: `vectors` maps a family name to an env action (in the env's
    action order); a single origin has the one family None."""

    def __init__(self, vectors: dict[str | None, np.ndarray], names: list[str]):
        self.vectors, self.names, self.trot = vectors, names, "duty_factor" in names

    @property
    def is_table(self) -> bool:
        return None not in self.vectors

    def require(self, families: list[str]) -> None:
        """Refuse a table that lacks a family the env's observations can have (before any training)."""
        missing = [f for f in families if f not in self.vectors] if self.is_table else []
        if missing:
            raise UserError(f"the action origin's table has no vector for families {missing}, which this env's "
                            f"distribution holds (it has {sorted(self.vectors)})")

    def at(self, observation: np.ndarray) -> np.ndarray:
        """The origin of one observation (a single origin ignores it)."""
        if not self.is_table:
            return self.vectors[None]
        family = table_key(observation, self.trot, self.vectors)
        if family not in self.vectors:
            raise UserError(f"the action origin's table has no vector for family {family!r} "
                            f"(it has {sorted(self.vectors)})")
        return self.vectors[family]

    def to_env(self, action: np.ndarray, observation: np.ndarray) -> np.ndarray:
        """The env action(s) of policy action(s) taken at observation(s): one row, or a batch of rows."""
        if not self.is_table:
            return to_env(action, self.vectors[None])
        action, observation = np.asarray(action), np.asarray(observation)
        if action.ndim == 1:
            return to_env(action, self.at(observation))
        return np.stack([to_env(a, self.at(o)) for a, o in zip(action, observation)])

    def meta(self) -> dict:
        """The checkpoint's record (by action name)."""
        named = {family: dict(zip(self.names, v.tolist())) for family, v in self.vectors.items()}
        return {FAMILIES: named} if self.is_table else named[None]

    def arrays(self) -> dict[str, np.ndarray]:
        """policy.npz's record: "origin" (one row, or one per family) and, for a table, "origin_families"."""
        if not self.is_table:
            return {"origin": self.vectors[None].astype(np.float64)}
        families = sorted(self.vectors)
        return {"origin": np.stack([self.vectors[f] for f in families]).astype(np.float64),
                "origin_families": np.array(families)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], names: list[str]) -> Origin | None:
        if "origin" not in arrays:
            return None
        if "origin_families" not in arrays:
            return cls({None: arrays["origin"]}, names)
        if arrays["origin"].shape != (arrays["origin_families"].size, len(names)):
            raise UserError(f"policy.npz's origin table is {arrays['origin'].shape}, not one row of "
                            f"{len(names)} actions per family ({arrays['origin_families'].size})")
        return cls(dict(zip((str(f) for f in arrays["origin_families"]), arrays["origin"])), names)


def make_origin(origin: dict | None, names: list[str]) -> Origin | None:
    """The Origin of a meta record ({name: value}, or {"families": {family: {name: value}}}) in the env's action
    order (an entry it does not name: 0, the spec's), or None. Refuses an unknown action or family name, or a
    value that is not finite and in [-1, 1], naming it."""
    if origin is None:
        return None
    if FAMILIES not in origin:
        return Origin({None: _vector(origin, names)}, names)
    known = [*family_names(trot="duty_factor" in names, push=True), TERRAIN]
    if not isinstance(origin[FAMILIES], dict):
        raise UserError(f"action origin table: {FAMILIES} must map family -> {{action: value}}, got {origin[FAMILIES]!r}")
    unknown = sorted(set(origin[FAMILIES]) - set(known))
    if unknown or not origin[FAMILIES]:
        raise UserError(f"action origin table names families {unknown or 'none'}; this env's are {', '.join(known)}")
    return Origin({family: _vector(v, names) for family, v in origin[FAMILIES].items()}, names)


def _vector(origin: dict[str, float], names: list[str]) -> np.ndarray:
    unknown = sorted(set(origin) - set(names))
    if unknown:
        raise UserError(f"action origin names {unknown}, which are not actions of this env ({', '.join(names)})")
    for name, value in origin.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and -1.0 <= value <= 1.0):
            raise UserError(f"action origin {name} = {value!r}: an origin entry is an env action, in [-1, 1]")
    return np.array([float(origin.get(name, 0.0)) for name in names])


def to_env(action: np.ndarray, origin: np.ndarray | None) -> np.ndarray:
    """The env action of a policy action about an origin vector (see the module docstring); the action itself
    without an origin."""
    if origin is None:
        return action
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    return np.where(a >= 0.0, origin + a * (1.0 - origin), origin + a * (1.0 + origin))


def read_origin(text: str | None) -> dict | None:
    """`--action-origin`: a JSON object (action name -> value, or {"families": {family: {name: value}}}), a JSON
    file holding one, or an evaluation.json (agents.evaluate): its Optuna vector, or with a `#lookup` suffix its
    lookup table. None: no origin."""
    if not text:
        return None
    source, _, part = text.partition("#")
    if part not in ("", "optuna", "lookup"):
        raise UserError(f"--action-origin {text!r}: the part after '#' is 'optuna' or 'lookup', got {part!r}")
    path = Path(source)
    try:
        value = json.loads(path.read_text() if path.is_file() else source)
    except json.JSONDecodeError as err:
        raise UserError(f"--action-origin is neither a JSON object nor a JSON file ({err}): {text!r}") from None
    evaluation = isinstance(value, dict) and ("contexts" in value or "optuna" in value)
    if part and not evaluation:
        raise UserError(f"--action-origin {text!r}: a '#{part}' suffix names a part of an evaluation.json, and "
                        f"{source} is not one")
    if evaluation:
        if part == "lookup":
            if "lookup" not in value:
                raise UserError(f"{source} has no lookup table (evaluate it with --lookup)")
            value = {FAMILIES: {f: row["best_params"] for f, row in value["lookup"][FAMILIES].items()}}
        else:
            value = value["optuna"].get("best_params")
    if not isinstance(value, dict):
        raise UserError(f"--action-origin must give an object of action name -> value, got {text!r}")
    return value
