"""What a lookup table is and how it plays: the engineer's baseline a tuner must beat, a fixed action vector per
context family, read from the observation (agents.lookup tunes one).

A family is what an engineer would tune for apart: the spec's EE mass (light < 1.5 kg, medium, heavy > 5 kg)
and, in trot, standing or walking (commanded forward speed above 0.05 m/s); the policy reads the spec and the
command from the observation and plays its family's vector.

A table may also hold a vector per family and push class, `family:class`, or per push class for every family,
`*:class`, played from the segment after one whose sensed force shows that class (`push_class`): "steady" (its
mean above 5 N, its spread below 0.3 x the mean: a step or a ramp once it has risen), "onset" (a larger spread,
the first segment with a push: a step's, a ramp's or a chirp's start, an impulse), "varying" (a larger spread
after that: a chirp swinging, a slow ramp rising), "after" (quiet again after a push: an impulse has ended).
Where the table has no entry for the class, the family's own plays (or `*`, a vector for every family).
`agents.lookup` tunes `family:steady` (on steps and ramps); a chirp from 0 Hz reads as a ramp for a segment or two
near its peaks (measured on the env's pushes, NOTES.md session 23). All classes but "steady" need the episode's
past: LookupPolicy remembers whether a push was sensed (it forgets at an observation of time 0, a new episode).
A table may also hold a vector for every observation whose controller reads the ground from its feet, `terrain`
(the observation's ground mode: the operator's switch off the flat floor, controllers.params `ground_model`); it
plays before any other key there. A residual's origin (agents.origin) takes the keys agents.lookup tunes and
`terrain`. Tables keyed by the sensed class over a menu of grid vectors were measured in session 27 (NOTES.md):
below Optuna's one vector on the suite.
"""

from __future__ import annotations

import math

import numpy as np

from quadmanip_gym.config import merge
from quadmanip_gym.envs.layout import FORCE_SCALE, GROUND_MODE, OBSERVATION, action_names

EE_MASS_BINS = (("light", 0.4, 1.5), ("medium", 1.5, 5.0), ("heavy", 5.0, 10.0))  # [kg]
WALKING_SPEED = 0.05  # [m/s] a commanded forward speed above it is walking
PUSH_CLASSES = {"steady": ["step", "ramp"]}  # push class -> the kinds agents.lookup tunes its vector on
ANY = "*"  # a table key's family that stands for every family
TERRAIN = "terrain"  # the table key of every observation whose controller reads the ground from its feet
QUIET_FORCE = 5.0  # [N] a segment's mean sensed force below it: no steady push
STEADY_SPREAD = 0.3  # a segment's force spread below this x its mean's size: a steady push


def families(trot: bool, command_speed: tuple[float, float], push: bool = False) -> dict[str, dict]:
    """Family name -> the env-config overrides that restrict the distribution to it (with `push`, also each
    family's push classes, `family:class`)."""
    gaits = {"": {}}
    if trot:
        low, high = command_speed
        gaits = {"-in_place": {"command_speed": [low, min(high, WALKING_SPEED)]}}
        if high > WALKING_SPEED:
            gaits["-walking"] = {"command_speed": [max(low, WALKING_SPEED), high]}
    out = {f"{name}{gait}": merge({"spec": {"ee_mass": [lo, hi]}}, overrides)
           for name, lo, hi in EE_MASS_BINS for gait, overrides in gaits.items()}
    classes = PUSH_CLASSES if push else {}
    return out | {f"{family}:{c}": merge(overrides, {"force": {"kinds": kinds}})
                  for family, overrides in out.items() for c, kinds in classes.items()}


def family_names(trot: bool, push: bool = False) -> list[str]:
    """Every family an observation can belong to (family_of), and with `push` every table key (table_key)."""
    return list(families(trot, (0.0, 2 * WALKING_SPEED), push))


def family_of(observation: np.ndarray, trot: bool) -> str:
    """The family of an observation: its spec's EE mass and, in trot, its commanded speed."""
    ee_mass = 10.0 ** float(OBSERVATION.read(observation, "spec")[3])
    name = next((n for n, _, hi in EE_MASS_BINS if ee_mass < hi), EE_MASS_BINS[-1][0])
    if trot:
        walking = float(OBSERVATION.read(observation, "command")[0]) > WALKING_SPEED
        name += "-walking" if walking else "-in_place"
    return name


def reads_ground(observation: np.ndarray) -> bool:
    """Whether the observation's controller reads the ground from its feet (its ground mode, not the terrain)."""
    return float(OBSERVATION.read(observation, "ground")[GROUND_MODE]) > 0.5


def push_class(observation: np.ndarray, pushed: bool = False) -> str | None:
    """The push class the last segment's sensed force shows: "steady"; "onset" or, if `pushed` (a push was sensed
    before in this episode), "varying"; quiet: "after" if `pushed`, else None (no push yet)."""
    mean = FORCE_SCALE * float(np.linalg.norm(OBSERVATION.read(observation, "force_mean")))
    spread = FORCE_SCALE * float(np.linalg.norm(OBSERVATION.read(observation, "force_std")))
    if mean >= QUIET_FORCE and spread <= STEADY_SPREAD * mean:
        return "steady"
    if max(mean, spread) >= QUIET_FORCE:
        return "varying" if pushed else "onset"
    return "after" if pushed else None


def table_key(observation: np.ndarray, trot: bool, keys, pushed: bool = False) -> str:
    """The key of a table (with keys `keys`) an observation plays: its family's push class if the table has one
    and the force shows it, else the class's entry for every family (`*:class`), else its family (or `*`)."""
    if TERRAIN in keys and reads_ground(observation):
        return TERRAIN
    family, push = family_of(observation, trot), push_class(observation, pushed)
    for key in (f"{family}:{push}", f"{ANY}:{push}") if push is not None else ():
        if key in keys:
            return key
    return ANY if family not in keys and ANY in keys else family


class LookupPolicy:
    """Plays the table's vector of the observation's family and sensed push class (action entries by name),
    remembering within an episode whether a push was sensed (which tells onset from varying, after from quiet)."""

    def __init__(self, env, table: dict[str, dict]):
        self.trot, self.pushed = env.trot, False
        names = action_names(env.trot)
        self.actions = {family: np.array([row["best_params"][n] for n in names], dtype=np.float32)
                        for family, row in table.items()}
        if any(not math.isfinite(float(v)) for a in self.actions.values() for v in a):
            raise ValueError("a lookup table's action is not finite")

    def __call__(self, observation) -> np.ndarray:
        if float(OBSERVATION.read(observation, "time")[0]) <= 0.0:  # a new episode
            self.pushed = False
        key = table_key(observation, self.trot, self.actions, self.pushed)
        self.pushed = self.pushed or push_class(observation) is not None
        return self.actions[key].copy()

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self(observation), None
