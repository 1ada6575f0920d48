"""Typed, validated parameters of the controller (units in the field names' docs).

Every model forbids unknown keys and non-finite numbers, so a typo or a NaN in a
config file fails with the field's name and its valid range.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from controllers.template import critical_damping


class Strict(BaseModel):
    """Base of all config models: unknown keys, NaN and inf are errors; instances are immutable."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _broadcast3(value):
    """Accept a scalar or a 3-sequence for a diagonal 3x3 matrix."""
    if isinstance(value, (int, float, np.floating, np.integer)):
        return (float(value),) * 3
    return tuple(value) if isinstance(value, (list, tuple, np.ndarray)) else value


def _positive3(description: str):
    """A per-axis diagonal (x, y, z), each entry finite and > 0."""
    return Annotated[
        tuple[Annotated[float, Field(gt=0, allow_inf_nan=False)], ...],
        BeforeValidator(_broadcast3),
        Field(min_length=3, max_length=3, description=description),
    ]


Mass3 = _positive3("diagonal mass [kg] per world axis, > 0")
Stiffness3 = _positive3("diagonal stiffness [N/m] per world axis, > 0")
Damping3 = _positive3("diagonal damping [N s/m] per world axis, > 0")


class ImpedanceParams(Strict):
    """The template of NOTES.md section 2: base tied to the world, EE tied to the base."""

    base_mass: Mass3
    base_stiffness: Stiffness3
    base_damping: Damping3
    ee_mass: Mass3
    ee_stiffness: Stiffness3
    ee_damping: Damping3

    @classmethod
    def critically_damped(cls, base_mass, base_stiffness, ee_mass, ee_stiffness) -> "ImpedanceParams":
        """Each subsystem critically damped as if decoupled, D = 2 sqrt(M K) (the paper's tuning)."""
        return cls(
            base_mass=base_mass,
            base_stiffness=base_stiffness,
            base_damping=tuple(critical_damping(_broadcast3(base_mass), _broadcast3(base_stiffness))),
            ee_mass=ee_mass,
            ee_stiffness=ee_stiffness,
            ee_damping=tuple(critical_damping(_broadcast3(ee_mass), _broadcast3(ee_stiffness))),
        )
