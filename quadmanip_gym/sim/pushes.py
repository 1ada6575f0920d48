"""External force profiles at the end-effector (world frame, newtons, seconds)."""

from __future__ import annotations

from abc import abstractmethod
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, field_validator

from controllers.params import Strict

Finite = Annotated[float, Field(allow_inf_nan=False)]
AXES = {"x": 0, "y": 1, "z": 2}


def _unit(direction) -> tuple[float, float, float]:
    d = np.asarray(direction, dtype=float)
    norm = np.linalg.norm(d)
    if d.shape != (3,) or not np.isfinite(norm) or norm == 0:
        raise ValueError(f"direction must be a non-zero finite 3-vector, got {direction}")
    return tuple(float(x) for x in d / norm)


class _DirectedForce(Strict):
    """A force of some magnitude along a fixed direction (normalised on input), starting at `onset`."""

    magnitude: Annotated[float, Field(ge=0, le=500, description="[N]")]
    direction: tuple[Finite, Finite, Finite] = (1.0, 0.0, 0.0)
    onset: Annotated[float, Field(ge=0, description="[s]")] = 0.2

    @field_validator("direction")
    @classmethod
    def _normalise(cls, value):
        return _unit(value)

    @abstractmethod
    def level(self, t: float) -> float:
        """The fraction of `magnitude` applied at time t."""

    def force(self, t: float) -> np.ndarray:
        return np.asarray(self.direction) * (self.magnitude * self.level(t))


class StepForce(_DirectedForce):
    """A force of constant magnitude switched on at `onset`."""

    kind: Literal["step"] = "step"

    def level(self, t: float) -> float:
        return 1.0 if t >= self.onset else 0.0


class ImpulseForce(_DirectedForce):
    """A rectangular pulse of `duration` seconds from `onset`."""

    kind: Literal["impulse"] = "impulse"
    duration: Annotated[float, Field(gt=0, le=5, description="[s]")] = 0.1

    def level(self, t: float) -> float:
        return 1.0 if self.onset <= t < self.onset + self.duration else 0.0


class RampForce(_DirectedForce):
    """A force rising linearly from 0 at `onset` to `magnitude` after `rise` seconds, then held."""

    kind: Literal["ramp"] = "ramp"
    rise: Annotated[float, Field(gt=0, le=10, description="[s]")] = 1.0

    def level(self, t: float) -> float:
        return min(max((t - self.onset) / self.rise, 0.0), 1.0)


class ChirpForce(Strict):
    """A linear chirp A sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 T))) along one axis, tau = t - onset in [0, T]."""

    kind: Literal["chirp"] = "chirp"
    amplitude: Annotated[float, Field(ge=0, le=500, description="[N]")]
    axis: Literal["x", "y", "z"] = "x"
    f0: Annotated[float, Field(ge=0, le=50, description="start frequency [Hz]")] = 0.0
    f1: Annotated[float, Field(ge=0, le=50, description="end frequency [Hz]")] = 5.0
    duration: Annotated[float, Field(gt=0, description="sweep time T [s]")] = 10.0
    onset: Annotated[float, Field(ge=0, description="[s]")] = 0.2

    def force(self, t: float) -> np.ndarray:
        out = np.zeros(3)
        tau = t - self.onset
        if 0.0 <= tau <= self.duration:
            phase = 2 * np.pi * (self.f0 * tau + (self.f1 - self.f0) * tau**2 / (2 * self.duration))
            out[AXES[self.axis]] = self.amplitude * np.sin(phase)
        return out


ForceProfile = Annotated[Union[StepForce, ChirpForce, ImpulseForce, RampForce], Field(discriminator="kind")]
