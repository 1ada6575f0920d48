"""Walking trot: contact schedule, touch-down handling and Raibert footholds (swing trajectories: controllers.swing).

Legs are ordered lf, lh, rf, rh. Diagonal pairs LF+RH and RF+LH alternate: leg i
has phase phi_i = (fs t + offset_i) mod 1 with offsets (0, 1/2, 1/2, 0); it is in
stance for phi < df and in swing for phi >= df, so a swing lasts (1 - df)/fs and
df > 0.5 gives four-stance windows of (df - 0.5)/fs.

Touch-down rule (the schedule is a plan; contact decides):
* early touch-down: a swing foot past half its swing that touches the ground
  becomes a stance foot at once;
* late touch-down: a foot whose swing time is over but that has not touched the
  ground stays a swing foot, descending at `touchdown_speed` below its foothold,
  until it touches or `max_touchdown_delay` has passed, then it is a stance foot
  anyway. A stance foot in the QP is a zero-acceleration constraint, so neither
  case can make the QP infeasible; they only decide where force may be applied.
* with `contact_decides` (the placement off the flat floor), the schedule waits for a
  late foot (its clock stands still), and a stance foot that falls off the ground it
  stood on for `LOST_CONTACT_TICKS` ticks is a late touch-down again.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from controllers.dynamics import RobotDynamics
from controllers.kernels import gait as gait_kernels
from controllers.params import FootPlacement, Strict
from controllers.state import yaw_angle, yaw_matrix
from controllers.swing import swing_reference

PHASE_OFFSETS = np.array([0.0, 0.5, 0.5, 0.0])  # lf, lh, rf, rh: LF+RH, then RF+LH
LOST_CONTACT_TICKS = 3  # a stance foot off the ground this many ticks in a row has lost it (contact_decides)
# The paper's gait parameters {duty factor, step frequency [Hz]}.
PAPER_GAITS = {"gp1": (0.55, 1.4), "gp2": (0.65, 1.4), "gp3": (0.55, 1.8), "gp4": (0.65, 1.8)}


class GaitParams(Strict):
    """A walking trot: the two high-level gait parameters (what an agent or an experiment chooses)."""

    duty_factor: Annotated[float, Field(ge=0.5, lt=0.95, description="stance time / gait period, in [0.5, 0.95)")]
    step_frequency: Annotated[float, Field(gt=0.2, le=4.0, description="gait cycles per second [Hz], in (0.2, 4]")]

    @property
    def swing_duration(self) -> float:
        return (1.0 - self.duty_factor) / self.step_frequency

    @property
    def stance_duration(self) -> float:
        return self.duty_factor / self.step_frequency


def scheduled_phase(t: float, step_frequency: float) -> np.ndarray:
    """(4,) gait phase of each leg in [0, 1)."""
    return np.mod(step_frequency * t + PHASE_OFFSETS, 1.0)


def _pair_stance(t: float, params: "GaitParams") -> tuple[bool, bool]:
    """Scheduled stance of the two diagonal pairs (LF+RH, RF+LH) at t, without arrays (hot path)."""
    phase = (params.step_frequency * t) % 1.0
    return phase < params.duty_factor, (phase + 0.5) % 1.0 < params.duty_factor


def scheduled_stance(t: float, params: GaitParams) -> np.ndarray:
    """(4,) bool: the legs the schedule puts in stance at time t (legs lf, lh, rf, rh)."""
    first, second = _pair_stance(t, params)
    return np.array([first, second, second, first])


def push_lean(force: np.ndarray, push_height: float, weight: float) -> np.ndarray:
    """Foothold shift [m, world] under which gravity balances a horizontal push at a height.

    A force F at height h above the feet tips the robot with moment F h; with the feet
    moved by F h / (m g) along F, the weight m g acting behind the support balances it.
    On two diagonal feet the QP cannot produce a moment about the support line, so without
    this shift it balances by accelerating the base, which biases the base position.
    """
    lean = np.asarray(force, dtype=float) * (push_height / weight)
    lean[2] = 0.0
    return lean


class TrotGait:
    """Decides each tick which feet stand and where swing feet should accelerate.

    Args:
        params: duty factor and step frequency.
        placement: swing height, foothold gain, touch-down settings (controller config).
        nominal_feet: (4, 3) contact points of the nominal stance in the base's horizontal
            frame (yaw only); only their pattern counts: footholds are placed with the
            pattern's centre under the centre of mass, so that two diagonal feet carry the
            weight without a tipping moment [m].
        swing_stiffness, swing_damping: Cartesian PD of the swing task [1/s^2, 1/s].
        compiled: the per-leg loop of `update` in one kernel (controllers.kernels.gait.gait_swings) instead of
            Python and NumPy per foot (the reference implementation).
    """

    def __init__(self, params: GaitParams, placement: FootPlacement, nominal_feet: np.ndarray,
                 swing_stiffness: float, swing_damping: float, compiled: bool = False):
        self.params = params
        self.placement = placement
        pattern = np.array(nominal_feet, dtype=float)
        pattern[:, :2] -= pattern[:, :2].mean(axis=0)
        pattern[:, 2] = 0.0
        self.pattern = pattern
        self.kp, self.kd = float(swing_stiffness), float(swing_damping)
        self.in_stance = np.ones(4, dtype=bool)
        self.liftoff = np.zeros((4, 3))
        self.foothold = np.zeros((4, 3))
        self._planned_foothold = np.zeros((4, 3))  # the foothold chosen at lift-off, before the lean
        self.swing_start = np.zeros(4)
        self._t_offset = 0.0
        self._planned = (True, True, True, True)  # the schedule's stance at the previous tick
        self._waiting, self._t_last = False, 0.0  # a late foot holds the schedule (placement.contact_decides)
        self._stood = np.zeros(4, dtype=bool)  # a stance foot has stood on the ground since it touched down
        self._lost = np.zeros(4, dtype=int)  # ticks a stance foot that stood has been off the ground
        self.compiled = compiled
        self.ground = None  # the slope footholds follow (controllers.ground.GroundEstimate; None: a flat floor)
        self.apex = placement.swing_height  # [m] the swings' apex above lift-off (over uneven ground: higher)
        self._legs = self._legs_numba if compiled else self._legs_numpy  # the per-leg loop's path, chosen once
        self._swinging, self._elapsed = np.zeros(4, dtype=bool), np.zeros(4)  # buffers of the compiled path
        self._acc, self._no_lean = np.zeros((4, 3)), np.zeros(3)
        # The compiled path's view of the legs (the same arrays, updated in place by the kernel).
        self._leg_arrays = gait_kernels.Legs(self.in_stance, self.swing_start, self._planned_foothold, self.liftoff,
                                             self.foothold, self._swinging, self._elapsed, self._acc)
        if compiled:  # compile (or load from numba's disk cache) now, not at the first swing
            warm = self._leg_arrays._replace(in_stance=self.in_stance.copy())
            gait_kernels.gait_swings(warm, gait_kernels.SwingShape(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0,
                                     self.in_stance, False, self._no_lean, self.foothold, np.zeros((12, 1)), np.zeros(1))

    def set_params(self, params: GaitParams, t: float) -> None:
        """Change duty factor or step frequency at time t, keeping each leg's phase continuous."""
        phase = scheduled_phase(t - self._t_offset, self.params.step_frequency)[0]
        self.params = params
        self._t_offset = t - phase / params.step_frequency  # leg 0's phase is unchanged at t

    def shift_time(self, dt: float) -> None:
        """Move the gait's clock by dt [s] (when the caller's time origin moves), keeping its state."""
        self._t_offset += dt
        self._t_last += dt
        self.swing_start += dt

    def phase(self, t: float) -> np.ndarray:
        """(4,) scheduled gait phase of each leg at t, in [0, 1)."""
        return scheduled_phase(t - self._t_offset, self.params.step_frequency)

    def reset(self, t: float = 0.0) -> None:
        """All feet down; the schedule starts at t."""
        self.in_stance[:] = True
        self.swing_start[:] = t
        self._t_offset = t
        self._planned = (True, True, True, True)
        self._waiting, self._t_last = False, t
        self._stood[:], self._lost[:] = False, 0
        self.apex = self.placement.swing_height

    def update(
        self,
        t: float,
        dyn: RobotDynamics,
        v: np.ndarray,
        touching: np.ndarray,
        command_vel: np.ndarray,
        lean: np.ndarray | None = None,
    ) -> tuple[tuple[bool, ...], np.ndarray | None]:
        """One tick: (stance tuple for the QP, (4, 3) desired swing accelerations [m/s^2, world] or None).

        `dyn` holds the current state's kinematics, `touching` the simulated contact of each foot.
        `lean` [m, world] shifts new footholds, e.g. so that gravity balances the moment of an
        external push (see `push_lean`).
        """
        if self._waiting:  # a late foot holds the schedule: the clock stands still until it touches down
            self._t_offset += t - self._t_last
        self._t_last = t
        first, second = _pair_stance(t - self._t_offset, self.params)
        planned = (first, second, second, first)  # lf, lh, rf, rh
        previous, self._planned = self._planned, planned
        if self.placement.contact_decides:
            self._regain(t, dyn, v, touching)
        stance, acc = self._legs(t, dyn, v, touching, command_vel, lean, previous, planned)
        if self.placement.contact_decides:
            late = t - self.params.swing_duration
            self._waiting = any(not stance[leg] and self.swing_start[leg] < late for leg in range(4))
        return stance, acc

    def _legs_numpy(self, t, dyn, v, touching, command_vel, lean, previous, planned):
        """`update`'s per-leg loop: lift-offs, touch-downs and the swing PD (Python and NumPy, the reference)."""
        p, fp = self.params, self.placement
        acc = None
        for leg in range(4):
            if self.in_stance[leg]:
                if not (previous[leg] and not planned[leg]):  # lift off on the schedule's stance -> swing edge
                    continue
                self._lift_off(leg, t, dyn, v, command_vel, lean)
            elif fp.retarget_swing and lean is not None:  # the lean as it is now, not as it was at lift-off
                self.foothold[leg, 0] = self._planned_foothold[leg, 0] + lean[0]
                self.foothold[leg, 1] = self._planned_foothold[leg, 1] + lean[1]
            elapsed = t - float(self.swing_start[leg])  # a Python float: cheaper scalar math below
            s = elapsed / p.swing_duration
            if (touching[leg] and s > 0.5) or (s > 1.0 and elapsed - p.swing_duration > fp.max_touchdown_delay):
                self.in_stance[leg] = True  # touched down (early or on time), or late and out of time
                continue
            if s <= 1.0:
                ref_pos, ref_vel, ref_acc = swing_reference(
                    self.liftoff[leg], self.foothold[leg], self.apex, s, p.swing_duration, fp.swing_lift
                )
            else:  # late touch-down: keep descending below the foothold
                ref_pos = self.foothold[leg] - np.array([0.0, 0.0, fp.touchdown_speed * (elapsed - p.swing_duration)])
                ref_vel, ref_acc = np.array([0.0, 0.0, -fp.touchdown_speed]), np.zeros(3)
            pos, vel = dyn.contact_point(leg), dyn.foot_jac[3 * leg : 3 * leg + 3] @ v
            if acc is None:
                acc = np.zeros((4, 3))
            acc[leg] = ref_acc + self.kp * (ref_pos - pos) + self.kd * (ref_vel - vel)
        return (bool(self.in_stance[0]), bool(self.in_stance[1]), bool(self.in_stance[2]), bool(self.in_stance[3])), acc

    def _legs_numba(self, t, dyn, v, touching, command_vel, lean, previous, planned):
        """`_legs_numpy` with the loop in one kernel (gait_kernels.gait_swings); the lift-offs stay here.
        A leg lifted off this tick has its foothold moved by the lean once more, to the same values."""
        if previous != planned:
            for leg in range(4):
                if self.in_stance[leg] and previous[leg] and not planned[leg]:
                    self._lift_off(leg, t, dyn, v, command_vel, lean)
        p, fp = self.params, self.placement
        retarget = fp.retarget_swing and lean is not None
        shape = gait_kernels.SwingShape(self.apex, p.swing_duration, fp.max_touchdown_delay, fp.touchdown_speed,
                                        self.kp, self.kd, fp.swing_lift)
        swinging = gait_kernels.gait_swings(self._leg_arrays, shape, t, touching, retarget,
                                            self._no_lean if lean is None else lean, dyn.contact_points_view,
                                            dyn.foot_jac, v)
        return tuple(self.in_stance.tolist()), self._acc if swinging else None

    def _regain(self, t: float, dyn: RobotDynamics, v: np.ndarray, touching) -> None:
        """Contact decides: a stance foot that stood on the ground and has been off it for `LOST_CONTACT_TICKS`
        ticks, falling (it slid off a step's edge; a foot the trunk lifts off is not), is a late touch-down again,
        descending from where it is."""
        for leg in range(4):
            if not self.in_stance[leg]:
                continue
            if touching[leg]:
                self._stood[leg], self._lost[leg] = True, 0
            elif self._stood[leg]:
                self._lost[leg] += 1
                if self._lost[leg] >= LOST_CONTACT_TICKS and dyn.foot_jac[3 * leg + 2] @ v < 0.0:
                    self._stood[leg], self._lost[leg] = False, 0
                    self.in_stance[leg] = False
                    self.swing_start[leg] = t - self.params.swing_duration
                    self.foothold[leg] = self._planned_foothold[leg] = dyn.contact_point(leg)

    def _lift_off(self, leg: int, t: float, dyn: RobotDynamics, v: np.ndarray, command_vel: np.ndarray, lean) -> None:
        """Start a swing: remember where the foot leaves and choose where it will land."""
        self.in_stance[leg] = False
        self.swing_start[leg] = t
        self._stood[leg], self._lost[leg] = False, 0
        self.liftoff[leg] = dyn.contact_point(leg)
        rotation = dyn.base_rotation
        base_vel = rotation @ v[:3]
        self.foothold[leg] = self._foothold(leg, dyn.com, base_vel, yaw_angle(rotation),
                                            command_vel)
        self._planned_foothold[leg] = self.foothold[leg]
        if lean is not None:
            self.foothold[leg, :2] += lean[:2]
        self.foothold[leg, 2] = self.liftoff[leg, 2]  # the ground where the foot left ...
        if self.ground is not None:  # ... and its slope over the step (controllers.ground.GroundEstimate)
            self.foothold[leg, 2] += self.ground.rise(self.liftoff[leg], self.foothold[leg])
            self._raise_apex(leg, t)

    def _raise_apex(self, leg: int, t: float) -> None:
        """The swings' apex over the ground the feet found, set as a pair lifts off (both legs alike), unless another
        foot is still mid-swing (after a change of gait): its swing keeps the apex it started with."""
        d = self.params.swing_duration
        if any(not self.in_stance[i] and self.swing_start[i] < t and t - self.swing_start[i] < d
               for i in range(4) if i != leg):
            return
        fp = self.placement
        self.apex = min(fp.swing_height + fp.swing_height_gain * self.ground.unevenness, fp.swing_height_max)

    def _foothold(self, leg: int, com, base_vel, base_yaw: float, command_vel) -> np.ndarray:
        """Raibert: the stance pattern around the centre of mass at touch-down, plus v T_stance / 2 and k (v - v_cmd)."""
        p = self.params
        hip_at_touchdown = com + yaw_matrix(base_yaw) @ self.pattern[leg] + command_vel * p.swing_duration
        velocity = np.array([base_vel[0], base_vel[1], 0.0])
        command = np.array([command_vel[0], command_vel[1], 0.0])
        return hip_at_touchdown + velocity * p.stance_duration / 2 + self.placement.raibert_gain * (velocity - command)
