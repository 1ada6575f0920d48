"""What went wrong during a closed-loop run, counted with reasons, and what the actuators did (joint speeds
against their limits, mechanical work)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from controllers.solver import Fallback
from controllers.wbc import ControlOutput

FALL_TILT = 0.6  # [rad] base tilt beyond which the robot has fallen
_COS_FALL_TILT = float(np.cos(FALL_TILT))


@dataclass
class Events:
    """What went wrong during a run, counted, and what the actuators did (speeds, mechanical work).

    `n_leg_joints` of the `n_joints` actuated joints (ctrl order) are the legs', the rest the arm's; a base below
    `fall_height` [m] (the robot's config) has fallen."""

    n_leg_joints: int
    n_joints: int
    fall_height: float
    fell: bool = False
    fall_reason: str = ""
    qp_failures: int = 0  # ticks whose primary solve failed
    held_torques: int = 0  # ticks where every solve failed and the previous torques were reused
    torque_limit_hits: int = 0  # ticks with a torque at its limit
    stance_contact_lost: int = 0  # foot-ticks with a stance foot (for the QP) not touching the ground
    velocity_limit_hits: int = 0  # ticks with any joint over its speed limit in the simulator
    failure_reasons: dict[str, int] = field(default_factory=dict)
    sensor_faults: dict[str, int] = field(default_factory=dict)  # ticks the wrist reading failed, by kind
    sensor_fault_reason: str = ""  # the first failure: its kind and time
    peak_speed_ratio: np.ndarray = field(init=False)  # max |qd| / qd_max per joint
    energy_legs: float = 0.0  # [J] sum over ticks of sum_i |tau_i qd_i| dt, leg joints
    energy_arm: float = 0.0  # [J] the same, arm joints

    def __post_init__(self):
        self.peak_speed_ratio = np.zeros(self.n_joints)

    def record(self, out: ControlOutput) -> None:
        if out.fallback:
            self.qp_failures += 1
            self.held_torques += out.fallback == Fallback.HELD
            key = f"{out.solve.solver}:{out.solve.status}"
            self.failure_reasons[key] = self.failure_reasons.get(key, 0) + 1
        self.torque_limit_hits += out.torque_saturated

    def check_fall(self, base_pos: np.ndarray, base_rotation: np.ndarray, ground: float = 0.0) -> None:
        """Base height above the `ground` under it [m] or tilt (of the true state x_k) beyond the thresholds is a
        fall, with its reason."""
        height, up = float(base_pos[2]) - ground, float(base_rotation[2, 2])  # up: cosine of the tilt
        if self.fell or (height >= self.fall_height and up >= _COS_FALL_TILT):
            return
        tilt = float(np.arccos(np.clip(up, -1.0, 1.0)))
        self.fell = True
        if height < self.fall_height:
            self.fall_reason = f"base height {height:.3f} m above the ground < {self.fall_height} m"
        else:
            self.fall_reason = f"base tilt {tilt:.3f} rad > {FALL_TILT} rad"

    def record_sensor_fault(self, kind: str, t: float) -> None:
        """A tick whose wrist reading failed (the controller held the last valid one)."""
        self.sensor_faults[kind] = self.sensor_faults.get(kind, 0) + 1
        if not self.sensor_fault_reason:
            self.sensor_fault_reason = f"wrist sensor {kind} at t = {t:.3f} s: the last valid reading held"

    def record_actuators(self, torques: np.ndarray, joint_speed: np.ndarray, inverse_limits: np.ndarray,
                         dt: float) -> None:
        """One tick's joint torques [N m] and the joint speeds [rad/s] they drove (after the step).

        Mechanical power counts every joint's |tau qd| (no joint gives energy back): |tau| . |qd|.
        """
        over, legs, arm = _tally_actuators(torques, joint_speed, inverse_limits, self.peak_speed_ratio,
                                           self.n_leg_joints)
        self.velocity_limit_hits += over
        self.energy_legs += legs * dt
        self.energy_arm += arm * dt

    @property
    def energy(self) -> float:
        """[J] the mechanical work of all joints so far."""
        return self.energy_legs + self.energy_arm

    def as_dict(self) -> dict:
        return {
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "qp_failures": self.qp_failures,
            "held_torques": self.held_torques,
            "torque_limit_hits": self.torque_limit_hits,
            "stance_contact_lost": self.stance_contact_lost,
            "velocity_limit_hits": self.velocity_limit_hits,
            "peak_speed_ratio": {"legs": float(self.peak_speed_ratio[:self.n_leg_joints].max()),
                                 "arm": [round(float(r), 4) for r in self.peak_speed_ratio[self.n_leg_joints:]]},
            "energy_J": {"legs": self.energy_legs, "arm": self.energy_arm, "total": self.energy},
            "failure_reasons": dict(self.failure_reasons),
            "sensor_faults": dict(self.sensor_faults),
            "sensor_fault_reason": self.sensor_fault_reason,
        }


@numba.njit(cache=True, nogil=True)
def _tally_actuators(torques, joint_speed, inverse_limits, peak_speed_ratio, n_leg_joints):
    """(any joint over its speed limit, |tau| . |qd| of the leg joints, of the arm joints); raises
    `peak_speed_ratio` to |qd| / qd_max where that is higher (one call a tick instead of ten NumPy calls)."""
    over, legs, arm = False, 0.0, 0.0
    for i in range(joint_speed.size):
        speed = abs(joint_speed[i])
        ratio = speed * inverse_limits[i]
        if ratio > peak_speed_ratio[i]:
            peak_speed_ratio[i] = ratio
        over = over or ratio > 1.0
        if i < n_leg_joints:
            legs += abs(torques[i]) * speed
        else:
            arm += abs(torques[i]) * speed
    return over, legs, arm
