"""The env's action and observation layouts: one table each, used both to build and to read them.

Policies read entries by name (`OBSERVATION.read(obs, "spec")`), never by index.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from quadmanip_gym.config import EnvConfig

LAYOUT = "v5-ground"  # stored with checkpoints; a checkpoint of another layout is refused, but for EARLIER_LAYOUTS

SPEC_KEYS = ("base_mass", "base_stiffness", "base_damping_ratio", "ee_mass", "ee_stiffness", "ee_damping_ratio")
GAIN_ACTIONS = tuple(f"{k}_scale" for k in SPEC_KEYS)  # commanded gain / spec gain, log-scaled
GAIT_ACTIONS = ("duty_factor", "step_frequency")  # trot only, linear
FORCE_SCALE = 50.0  # [N] the observation's force entries are newtons / FORCE_SCALE


def action_names(trot: bool) -> tuple[str, ...]:
    """The action entries, in order: the six gain scales, and in trot the gait's two."""
    return GAIN_ACTIONS + GAIT_ACTIONS if trot else GAIN_ACTIONS


def to_physical(ranges, name: str, value: float) -> float:
    """An action value in [-1, 1] -> its physical value.

    A gain scale is high^a for a >= 0 and low^-a below (range [low <= 1, high >= 1]): 1 at a = 0, the spec
    itself. A duty factor or a frequency is linear over its range."""
    low, high = getattr(ranges, name)
    if name in GAIN_ACTIONS:
        return float(high**value if value >= 0 else low ** (-value))
    return float(low + (high - low) * 0.5 * (value + 1.0))


def to_action(ranges, name: str, physical: float) -> float:
    """A physical value -> its action value (clipped to [-1, 1])."""
    low, high = getattr(ranges, name)
    if name in GAIN_ACTIONS:
        bound = high if physical >= 1.0 else low
        a = math.log(physical) / math.log(bound) * (1.0 if physical >= 1.0 else -1.0) if bound != 1.0 else 0.0
    else:
        a = 2.0 * (physical - low) / (high - low) - 1.0 if high > low else 0.0
    return float(np.clip(a, -1.0, 1.0))


class Entry(NamedTuple):
    name: str
    size: int
    meaning: str


class Layout:
    """A flat float32 vector made of named entries, in table order."""

    def __init__(self, entries: tuple[Entry, ...]):
        self.entries = entries
        self.slices: dict[str, slice] = {}
        start = 0
        for e in entries:
            self.slices[e.name] = slice(start, start + e.size)
            start += e.size
        self.size = start

    def pack(self, **values) -> np.ndarray:
        """The vector from every entry's values (a missing entry is an error, an unused one is passed as 0)."""
        missing = set(self.slices) - set(values)
        unknown = set(values) - set(self.slices)
        if missing or unknown:
            raise KeyError(f"observation entries missing {sorted(missing)}, unknown {sorted(unknown)}")
        out = np.zeros(self.size)
        for name, s in self.slices.items():
            out[s] = values[name]
        return out.astype(np.float32)

    def read(self, vector: np.ndarray, name: str) -> np.ndarray:
        """One entry of a vector (or of a batch of vectors, along the last axis)."""
        return np.asarray(vector)[..., self.slices[name]]

    def describe(self) -> str:
        return "\n".join(f"{s.start}:{s.stop} {e.name}: {e.meaning}" for e, s in zip(self.entries, self.slices.values()))

    @classmethod
    def from_table(cls, table: str) -> "Layout":
        """A layout from a text table, one entry a line: name, size, meaning (blank lines are skipped)."""
        rows = (line.split(None, 2) for line in table.strip().splitlines() if line.strip())
        return cls(tuple(Entry(name, int(size), meaning) for name, size, meaning in rows))


OBSERVATION = Layout.from_table("""
spec               6  log10 of the spec: M_b [kg], K_b [N/m], zeta_b, M_e [kg], K_e [N/m], zeta_e
force_mean         3  EE force over the last segment, mean [N] / 50
force_std          3  EE force over the last segment, standard deviation [N] / 50
base_displacement  3  base displacement from its desired position [m] x 10
base_velocity      3  base velocity [m/s]
ee_displacement    3  EE displacement from its desired position [m] x 10
ee_velocity        3  EE velocity [m/s]
gait_phase         2  gait phase of leg LF as (sin, cos) (trot; 0 in stance)
stance             4  stance flags of legs lf, lh, rf, rh (1 stance)
seen_error         2  last segment's dimensionless base and EE errors as the robot sees them: its state estimate against the spec's template driven by the force it sensed
action             8  the parameters in force, as action values in [-1, 1] (the gait's two trot only)
command            2  commanded planar velocity [m/s] (trot)
time               1  time since the episode start / episode duration
ground             4  the controller's ground mode (1: it reads the ground from its feet, ground_model; 0: a flat floor), and the ground as the feet found it (controllers.ground.GroundSense): touch-downs' RMS height about their plane [m] x 100, its tilt [rad], the feet's slide [m/s] x 10
""")
GROUND_SCALE = np.array([100.0, 1.0, 10.0])  # the ground entry's scales of (unevenness [m], tilt [rad], slide [m/s])
GROUND_MODE = 0  # the ground entry's index of the controller's mode (what a table keyed by the ground reads)

# Layouts this one extends by entries at its end: a checkpoint of one plays on the observation's first entries
# (its size here), so older tuners keep working; it cannot be trained on (resumed) with this layout.
EARLIER_LAYOUTS = {"v4-measured": OBSERVATION.slices["ground"].start}


def action_ranges(cfg: EnvConfig) -> dict[str, list[float]]:
    """The physical range of each action entry of an env config, as checkpoints record it."""
    return {name: [float(x) for x in getattr(cfg.actions, name)] for name in action_names(cfg.mode == "trot")}


def gait_clamp(cfg: EnvConfig) -> dict[str, float]:
    """The trot's clamp of the gait box (`sampling.clamp_gait`), as checkpoints record it ({} in stance)."""
    a = cfg.actions
    return {"min_step_frequency": a.min_step_frequency, "max_swing_duration": a.max_swing_duration} if (
        cfg.mode == "trot") else {}
