"""What a terrain is: the kinds of ground the robot can stand on, their ranges, and how one is read or drawn.

Kinds (each a typed spec whose defaults are the top of its range, the hardest; `parse_terrain` reads a name, a dict
or a JSON string; quadmanip_gym.sim.terrain_model makes the geometry):
* `flat`: the floor plane; the model is the robot's own, bit for bit.
* `slope`: the floor plane tilted by `angle_deg` (<= 15) so that it rises along `heading_deg`, through the origin.
* `steps`: a field of square steps `cell_m` wide, each `0`-`height_m` high (<= 8 cm), one box a cell.
* `rough`: a smooth random heightfield within +-`amplitude_m` (<= 4 cm), wavelengths 0.5-2 m.
* `slippery`: patches of friction mu drawn in `patch_friction` (>= 0.3) on the floor's 0.8.
"""

from __future__ import annotations

import json
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, TypeAdapter

from controllers.params import Strict
from quadmanip_gym.errors import ConfigError

KINDS = ("flat", "slope", "steps", "rough", "slippery")


class Flat(Strict):
    kind: Literal["flat"] = "flat"


class Slope(Strict):
    kind: Literal["slope"] = "slope"
    angle_deg: Annotated[float, Field(ge=0, le=15, description="inclination [deg], in [0, 15]")] = 15.0
    heading_deg: Annotated[float, Field(ge=-180, le=180, description="uphill direction [deg from +x]")] = 0.0


class Steps(Strict):
    kind: Literal["steps"] = "steps"
    height_m: Annotated[float, Field(gt=0, le=0.08, description="highest step [m], in (0, 0.08]")] = 0.08
    cell_m: Annotated[float, Field(ge=0.2, le=2.0, description="step width [m], in [0.2, 2]")] = 0.5
    seed: Annotated[int, Field(ge=0)] = 0


class Rough(Strict):
    kind: Literal["rough"] = "rough"
    amplitude_m: Annotated[float, Field(gt=0, le=0.04, description="largest |height| [m], in (0, 0.04]")] = 0.04
    seed: Annotated[int, Field(ge=0)] = 0


class Slippery(Strict):
    kind: Literal["slippery"] = "slippery"
    patch_friction: tuple[Annotated[float, Field(ge=0.3, le=0.8)], Annotated[float, Field(ge=0.3, le=0.8)]] = (0.3, 0.3)
    coverage: Annotated[float, Field(gt=0, le=0.8, description="share of the field under patches")] = 0.4
    seed: Annotated[int, Field(ge=0)] = 0


Terrain = Annotated[Flat | Slope | Steps | Rough | Slippery, Field(discriminator="kind")]
_ADAPTER = TypeAdapter(Terrain)
def parse_terrain(value) -> Terrain:
    """A terrain from None (flat), a spec, a kind's name (its defaults), a dict or a JSON object string."""
    if value is None:
        return Flat()
    if isinstance(value, (Flat, Slope, Steps, Rough, Slippery)):
        return value
    if isinstance(value, str):
        text = value.strip()
        value = json.loads(text) if text.startswith("{") else {"kind": text}
    if isinstance(value, dict) and value.get("kind") not in KINDS:
        raise ConfigError(f"terrain kind {value.get('kind')!r} is not one of {', '.join(KINDS)}")
    try:
        return _ADAPTER.validate_python(value)
    except ValueError as err:
        raise ConfigError(f"terrain {value}: {err}") from None


def drawn_per_episode(setting) -> bool:
    """Whether an env's `terrain` setting is drawn per episode ("random" or a list of specs), not one terrain."""
    return isinstance(setting, (str, tuple))


def sample_terrain(rng: np.random.Generator, share: float = 1.0, setting: str | tuple = "random") -> Terrain:
    """A terrain drawn for an episode (an env's `terrain`: "random" or a list): the flat floor with probability
    1 - `share`, otherwise for "random" a kind (flat among them), uniformly, then its values uniformly over their
    ranges and a fresh seed; for a list, one of its terrains, uniformly, its values as given and a fresh seed (a
    new layout). (A share of 1 draws no coin, so its draws are what they were before the share existed.)"""
    if share < 1.0 and rng.uniform() >= share:
        return Flat()
    if setting != "random":
        chosen, seed = setting[int(rng.integers(len(setting)))], int(rng.integers(2**31))
        return chosen.model_copy(update={"seed": seed}) if "seed" in type(chosen).model_fields else chosen
    kind, seed = KINDS[int(rng.integers(len(KINDS)))], int(rng.integers(2**31))
    if kind == "slope":
        return Slope(angle_deg=rng.uniform(0.0, 15.0), heading_deg=rng.uniform(-180.0, 180.0))
    if kind == "steps":
        return Steps(height_m=rng.uniform(0.01, 0.08), seed=seed)
    if kind == "rough":
        return Rough(amplitude_m=rng.uniform(0.005, 0.04), seed=seed)
    if kind == "slippery":
        low = rng.uniform(0.3, 0.5)
        return Slippery(patch_friction=(low, low), seed=seed)
    return Flat()
