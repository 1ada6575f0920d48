"""Typed, validated parameters of the controller (units in the field names' docs).

Every model forbids unknown keys and non-finite numbers, so a typo or a NaN in a
config file fails with the field's name and its valid range.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator


def damping(mass, stiffness, ratio=1.0):
    """[N s/m] the damping of mass [kg] and stiffness [N/m] at damping ratio `ratio` (1: critical): 2 ratio sqrt(M K)."""
    mass = np.asarray(mass, dtype=float)
    stiffness = np.asarray(stiffness, dtype=float)
    if np.any(~np.isfinite(mass)) or np.any(mass <= 0):
        raise ValueError(f"mass must be finite and > 0 kg, got {mass}")
    if np.any(~np.isfinite(stiffness)) or np.any(stiffness <= 0):
        raise ValueError(f"stiffness must be finite and > 0 N/m, got {stiffness}")
    return 2.0 * ratio * np.sqrt(mass * stiffness)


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
    """The template (eqs. 2-3): base tied to the world, EE tied to the base."""

    base_mass: Mass3
    base_stiffness: Stiffness3
    base_damping: Damping3
    ee_mass: Mass3
    ee_stiffness: Stiffness3
    ee_damping: Damping3

    @classmethod
    def paper_nominal(cls, scale=None) -> "ImpedanceParams":
        """The paper's nominal gains: base 92 kg, 1000 N/m, 610 N s/m; EE 4 kg, 500 N/m, 90 N s/m. `scale` (a
        robot's quadmanip_gym.robots.TemplateScale) moves the base's mass and damping to another robot."""
        mass, damping = (92.0, 610.0) if scale is None else scale.base(92.0, 610.0)
        return cls(base_mass=mass, base_stiffness=1000, base_damping=damping, ee_mass=4, ee_stiffness=500,
                   ee_damping=90)

    @classmethod
    def critically_damped(cls, base_mass, base_stiffness, ee_mass, ee_stiffness) -> "ImpedanceParams":
        """Each subsystem critically damped as if decoupled, D = 2 sqrt(M K) (the paper's tuning)."""
        return cls(
            base_mass=base_mass,
            base_stiffness=base_stiffness,
            base_damping=tuple(damping(_broadcast3(base_mass), _broadcast3(base_stiffness))),
            ee_mass=ee_mass,
            ee_stiffness=ee_stiffness,
            ee_damping=tuple(damping(_broadcast3(ee_mass), _broadcast3(ee_stiffness))),
        )


PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Positive3 = _positive3("per-axis gain, > 0")


class QPWeights(Strict):
    """Weights of the cost of eq. 4 (diagonals of Q_b, Q_a, Q_r).

    `arm_weight(ee_mass)` is Q_a for a template EE mass.

    Each is scaled to its residual's unit: the base rows are in N and N m, the
    arm rows in rad/s^2; the force regularisation pulls towards the weight share
    (see controllers.ingredients.Regularization), so it does not bias the base.
    """

    base_linear: PositiveFloat  # Q_b, rows of M_b xdd_b - F_b^d [1/N^2]
    base_angular: PositiveFloat  # Q_b, rows of I_b wdot_b - T_b^d [1/(N m)^2]
    arm: PositiveFloat  # Q_a [1/(rad/s^2)^2] at the template EE mass arm_reference_mass
    arm_reference_mass: PositiveFloat = 0.4  # [kg]
    # Q_a = arm (M_e / arm_reference_mass)^arm_mass_exponent: a heavier rendered EE gets more of the arm's
    # authority against the base task (measured in NOTES.md, session 9); 0 keeps Q_a = arm at every mass.
    arm_mass_exponent: Annotated[float, Field(ge=0.0, le=2.0)] = 0.0
    acceleration: NonNegativeFloat  # Q_r on u_dot
    force: NonNegativeFloat  # Q_r on ground reaction forces minus the weight share [1/N^2]
    swing_slack: PositiveFloat  # Q_r on the swing slacks [1/(m/s^2)^2]

    def arm_weight(self, ee_mass) -> float:
        """Q_a for the template's EE mass [kg] (the mean over the axes of a per-axis mass)."""
        mass = float(np.mean(ee_mass))
        return self.arm * (mass / self.arm_reference_mass) ** self.arm_mass_exponent


class FootPlacement(Strict):
    """Swing and foothold settings of the trot (controllers.gait)."""

    swing_height: Annotated[float, Field(gt=0.0, le=0.3, description="apex of the swing above lift-off [m]")]
    raibert_gain: Annotated[float, Field(ge=0.0, le=1.0, description="foothold gain on (v - v_cmd) [s]")]
    retarget_swing: bool = Field(description="swing feet follow the lean as it changes (not only its value at lift-off)")
    touchdown_speed: Annotated[float, Field(gt=0.0, le=2.0, description="late touch-down descent [m/s]")]
    max_touchdown_delay: Annotated[float, Field(ge=0.0, le=0.5, description="late touch-down give-up time [s]")]
    # The share of the swing the foot rises before it moves horizontally, and comes down after it stops (0: both
    # over the whole swing): over a step's edge rather than into it (controllers.gait.swing_reference).
    swing_lift: Annotated[float, Field(ge=0.0, le=0.4, description="lift-before-move share of the swing")] = 0.0
    # Contact decides the step, not the clock: a foot late to touch down holds the schedule (the other legs keep
    # standing) until it touches or gives up, and a stance foot that loses the ground it stood on (slides off an
    # edge) is a late touch-down again (controllers.gait.TrotGait).
    contact_decides: bool = False
    # Where the controller reads the ground from its feet, the apex rises over ground they found uneven: each swing's
    # apex is swing_height + swing_height_gain x the RMS height of the feet's last touch-downs about their plane
    # (controllers.ground.GroundEstimate.unevenness, at lift-off), at most swing_height_max (gain 0: a fixed apex).
    swing_height_gain: Annotated[float, Field(ge=0.0, le=20.0, description="apex rise per RMS unevenness")] = 0.0
    swing_height_max: Annotated[float, Field(gt=0.0, le=0.3, description="largest apex [m]")] = 0.3

    @model_validator(mode="after")
    def _apex_range(self):
        if self.swing_height_max < self.swing_height:
            raise ValueError(f"swing_height_max {self.swing_height_max} is below swing_height {self.swing_height}")
        return self


class JointFriction(Strict):
    """The joints' friction the controller compensates (`ControllerParams.compensate_friction`): per group, a
    Coulomb term smoothed over `velocity_scale` and a viscous term, added to the bias torques h at the measured joint
    velocity: tau_f = c tanh(qd / velocity_scale) + b qd."""

    legs_coulomb_nm: NonNegativeFloat = 0.0  # c [N m]
    legs_viscous_nms: NonNegativeFloat = 0.0  # b [N m s/rad], beyond the model's joint damping
    arm_coulomb_nm: NonNegativeFloat = 0.0
    arm_viscous_nms: NonNegativeFloat = 0.0
    velocity_scale: PositiveFloat  # [rad/s] (ControllerParams.friction_velocity_scale)


class ControllerParams(Strict):
    """Everything the whole-body controller needs besides the impedance template."""

    control_period: Annotated[float, Field(gt=0, le=0.01, description="[s]")]
    weights: QPWeights
    orientation_stiffness: Positive3  # K_r [N m/rad]
    orientation_damping: Positive3  # D_r [N m s/rad]
    posture_stiffness: PositiveFloat  # K_p of eq. 9 [1/s^2]
    posture_damping: PositiveFloat  # D_p of eq. 9 [1/s]
    friction_coefficient: Annotated[float, Field(gt=0, le=2.0)]  # mu of the pyramids (<= the floor's)
    min_normal_force: NonNegativeFloat  # f_min [N] on stance feet
    max_normal_force: PositiveFloat  # f_max [N]
    # The metric of the arm's pseudo-inverse and null space (eq. 8): "kinematic" (identity: the smallest joint
    # motion that moves the EE) or "dynamically_consistent" (the paper's M_a: the least kinetic energy, which
    # without rotor inertias in the model drives the light wrist fastest and lets it drift).
    arm_pseudo_inverse: Literal["kinematic", "dynamically_consistent"]
    # Where the EE spring (K_e, D_e) is anchored: "base", the actual base (the paper's x_be = x_e - x_b), or
    # "template", the template's base state, which the controller integrates from the measured force (so that
    # the EE renders the template in the world when the real base sways under the gait).
    ee_spring_anchor: Literal["base", "template"]
    pinv_damping: NonNegativeFloat  # largest damping lambda of the arm pseudo-inverse
    manipulability_threshold: PositiveFloat  # below it the damping ramps up to pinv_damping
    joint_limit_horizon: PositiveFloat  # add eq. 21 bounds only when a limit is reachable within this time [s]
    # The position bounds' braking: 0 stops a joint at its limit within one tick (eq. 21, which a fast joint's torque
    # limits may not allow: a failed QP); a share s in (0, 1] bounds it viably instead, braking early at s times the
    # deceleration its torque limit gives the joint's own inertia (at the model's neutral posture): JointLimits.
    position_braking: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    joint_speed_limits: bool  # bound qdd so that every joint stays within its speed limit (the model's)
    speed_limit_margin: Annotated[float, Field(gt=0.0, le=1.0)]  # the QP's speed bound, as a fraction of the limit
    # The speed bound holds |qd + T qdd| <= qd_max with T this [s] (None: the control period, the ideal drives'
    # one-tick response); drives that lag want T ~ the period plus their lag and delay.
    speed_limit_horizon: Annotated[float, Field(gt=0.0, le=0.1)] | None = None
    swing_stiffness: PositiveFloat  # Cartesian PD of the swing task [1/s^2]
    swing_damping: PositiveFloat  # [1/s]
    foot_placement: FootPlacement
    # The trot's settings where the controller reads the ground from its feet (`ground_model` feet, or auto off the
    # flat floor): a blind robot on unknown ground lifts higher and before it moves, and lets contact end each step
    # (None: `foot_placement`).
    terrain_foot_placement: FootPlacement | None = None
    solver: Annotated[str, Field(pattern=r"^[a-z_]+$")]  # "daqp", "piqp" or any qpsolvers name
    fallback_solver: Annotated[str, Field(pattern=r"^[a-z_]+$")]  # tried when `solver` fails
    fallback_regularization: PositiveFloat  # added to the Hessian diagonal on the fallback try
    # The per-tick numeric glue: "numba" (compiled kernels, controllers.kernels) or "numpy" (their NumPy twins, the
    # implementation the compiled one is tested equal to).
    hot_path: Literal["numba", "numpy"]
    # Where the EE force the controller renders comes from: "sensor" (the wrist F/T sensor, guarded against
    # failed readings) or "observer" (the arm's momentum observer, controllers.observer, from joint torques).
    force_source: Literal["sensor", "observer"] = "sensor"
    observer_gain: Annotated[float, Field(gt=0, le=500)] = 150.0  # K [1/s]: the observer lags by ~1/K
    # Drives whose torque is set through the motor current, with no torque loop after the reducer (B1's and the
    # Z1's), leave their friction to the controller: it adds the plant's nominal joint friction (the robot's
    # realistic profile: its identified model, not the friction an episode draws) to h, smoothed over this
    # velocity [rad/s] (sim.senses); the ideal plant has none to compensate. HyQ's and the Gen3's torque loops remove
    # their own, so they compensate none.
    compensate_friction: bool = False
    friction_velocity_scale: PositiveFloat = 0.02
    # The ground the controller assumes (controllers.ground): "flat" (a level floor: contact points at the spheres'
    # bottoms, vertical pyramids; walking, footholds at lift-off height and a fixed anchor height), "feet" (the plane
    # through the feet at t = 0 and, walking, their last touch-downs, smoothed over `ground_smoothing` [s]) or "auto"
    # (the operator's switch: "flat" on the flat floor, "feet" on any other terrain; the controller is told no more
    # of the terrain than that).
    ground_model: Literal["auto", "flat", "feet"] = "auto"
    ground_smoothing: Annotated[float, Field(gt=0, le=5.0)] = 0.3

    def trot_placement(self, reads_ground: bool) -> FootPlacement:
        """The trot's swing and foothold settings: off the flat floor (the controller reads the ground from its feet)
        `terrain_foot_placement` where there is one, else `foot_placement`."""
        if reads_ground and self.terrain_foot_placement is not None:
            return self.terrain_foot_placement
        return self.foot_placement

    @model_validator(mode="after")
    def _force_range(self):
        if self.max_normal_force <= self.min_normal_force:
            raise ValueError(
                f"max_normal_force ({self.max_normal_force} N) must exceed min_normal_force ({self.min_normal_force} N)"
            )
        return self
