"""The env's reward: how far the robot is from the template the user asked for, and what it cost.

Rendering error = the segment's RMS 3D distance between the robot and the *spec's* template
(driven by the force that acted, started with the episode: the simulator's truth), for base and EE, each divided by a
scale that depends only on the spec and the push: the spec's static displacement under the
push's magnitude, at least `scale_floor`. No action can change the scale, and commanding gains
other than the spec's pays only if the robot then renders the spec better.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Columns of a segment's per-tick rows (world frame, displacements from the desired positions [m]).
ROBOT_BASE, ROBOT_EE = slice(0, 3), slice(3, 6)
COMMANDED_BASE, COMMANDED_EE = slice(6, 9), slice(9, 12)  # the template of the gains in force
SPEC_BASE, SPEC_EE = slice(12, 15), slice(15, 18)  # the template of the spec
FORCE = slice(18, 21)  # the EE force the controller used [N] (sensed or observed)
SEEN_BASE, SEEN_EE = slice(21, 24), slice(24, 27)  # the robot as the controller saw it (its state estimate)
SENSED_SPEC_BASE, SENSED_SPEC_EE = slice(27, 30), slice(30, 33)  # the spec's template driven by the used force
N_COLUMNS = 33


def error_scale(spec: dict[str, float], magnitude: float, floor: float) -> tuple[float, float]:
    """[m] (base, EE) scales: the spec's static displacements F / K_b and F / K_b + F / K_e, at least `floor`."""
    base = magnitude / spec["base_stiffness"]
    ee = base + magnitude / spec["ee_stiffness"]
    return max(base, floor), max(ee, floor)


def rms_distance(actual: np.ndarray, reference: np.ndarray) -> float:
    """[m] RMS over the rows of the 3D distance between two (N, 3) trajectories."""
    if len(actual) == 0:
        return 0.0
    return float(np.sqrt(np.mean(np.sum((actual - reference) ** 2, axis=1))))


class SegmentErrors(NamedTuple):
    render: tuple[float, float]  # (base, EE) against the spec's template, dimensionless
    track: tuple[float, float]  # (base, EE) against the commanded template, dimensionless
    render_mm: dict[str, list[float]]  # per axis RMS [mm] against the spec's template, base and EE
    seen: tuple[float, float]  # (base, EE) what the robot can measure of `render`: its estimate against the spec's
    # template driven by the force it sensed, dimensionless


def segment_errors(rows: np.ndarray, scale: tuple[float, float]) -> SegmentErrors:
    """The errors of a segment's rows (columns as above)."""
    sb, se = scale
    render = (rms_distance(rows[:, ROBOT_BASE], rows[:, SPEC_BASE]) / sb,
              rms_distance(rows[:, ROBOT_EE], rows[:, SPEC_EE]) / se)
    track = (rms_distance(rows[:, ROBOT_BASE], rows[:, COMMANDED_BASE]) / sb,
             rms_distance(rows[:, ROBOT_EE], rows[:, COMMANDED_EE]) / se)
    if len(rows):
        per_axis = {body: (1e3 * np.sqrt(np.mean((rows[:, a] - rows[:, r]) ** 2, axis=0))).tolist()
                    for body, a, r in (("base", ROBOT_BASE, SPEC_BASE), ("ee", ROBOT_EE, SPEC_EE))}
    else:
        per_axis = {"base": [0.0] * 3, "ee": [0.0] * 3}
    seen = (rms_distance(rows[:, SEEN_BASE], rows[:, SENSED_SPEC_BASE]) / sb,
            rms_distance(rows[:, SEEN_EE], rows[:, SENSED_SPEC_EE]) / se)
    return SegmentErrors(render, track, per_axis, seen)


def combined(errors: tuple[float, float], weights) -> float:
    """One dimensionless error: the reward's weighted mean of the base's and the EE's."""
    wb, we = weights.render_base, weights.render_ee
    return (wb * errors[0] + we * errors[1]) / (wb + we) if wb + we > 0 else 0.0


def reward_terms(weights, errors: SegmentErrors, seconds: float, energy_j: float, fell: bool,
                 qp_failures: int, saturation: float, speed_hits: int) -> dict[str, float]:
    """Each term of the reward (negative costs); their sum is the reward. Names = the weights' names."""
    w = weights
    return {
        "render_base": -w.render_base * errors.render[0] * seconds,
        "render_ee": -w.render_ee * errors.render[1] * seconds,
        "energy": -w.energy * energy_j,
        "fall": -w.fall * float(fell),
        "qp_failures": -w.qp_failures * qp_failures,
        "saturation": -w.saturation * saturation,
        "speed_limit": -w.speed_limit * speed_hits,
    }
