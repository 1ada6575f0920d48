"""Stream a run to Rerun: the robot in 3D, base and EE actual vs reference, forces, contacts, the QP.

Modes: "spawn" (start a viewer), "connect" or "connect:URL" (a running viewer, e.g.
rerun+http://127.0.0.1:9876/proxy), "save:PATH.rrd" (a file; the default where there is
no display). Logging is decimated (`every` ticks); a loop without a logger pays nothing.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from quadmanip_gym.robot import FOOT_SITES, Robot

AXES = "xyz"


def default_mode(out_dir: str | Path = ".") -> str:
    """`spawn` where a display exists, else saving to `out_dir`/run.rrd."""
    return "spawn" if os.environ.get("DISPLAY") else f"save:{Path(out_dir) / 'run.rrd'}"


class RerunLogger:
    """One recording of a closed loop.

    Args:
        robot: the generated model (for the primitive shapes of its bodies).
        mode: "spawn", "connect[:URL]" or "save:PATH".
        app_id: the recording's application id.
        every: log every this many control ticks (10: 100 Hz at 1 kHz control).
    """

    def __init__(self, robot: Robot, mode: str, app_id: str = "quadmanip", every: int = 10):
        import rerun as rr
        import rerun.blueprint as rrb

        self._rr = rr
        self.every = int(every)
        if self.every < 1:
            raise ValueError(f"every must be >= 1 tick, got {every}")
        self.rec = rr.RecordingStream(app_id)
        kind, _, target = mode.partition(":")
        if kind == "save":
            if not target:
                raise ValueError("rerun mode 'save' needs a path: save:PATH.rrd")
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(target)
        elif kind == "spawn":
            self.rec.spawn()
        elif kind == "connect":
            self.rec.connect_grpc(target) if target else self.rec.connect_grpc()
        else:
            raise ValueError(f"rerun mode {mode!r}: use 'spawn', 'connect', 'connect:URL' or 'save:PATH.rrd'")
        self.model = robot.mj_model
        self._bodies = list(range(1, self.model.nbody))
        self._paths = {b: f"/world/robot/{self.model.body(b).name}" for b in self._bodies}
        self.rec.send_blueprint(
            rrb.Blueprint(
                rrb.Horizontal(
                    rrb.Spatial3DView(origin="/world", name="robot"),
                    rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/base/{a}", name=f"base {a} [m]") for a in AXES]),
                    rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/ee/{a}", name=f"EE {a} [m]") for a in AXES]),
                    rrb.Vertical(
                        rrb.TimeSeriesView(origin="/plots/force", name="EE force [N]"),
                        rrb.TimeSeriesView(origin="/plots/contacts", name="stance"),
                        rrb.TimeSeriesView(origin="/plots/qp", name="QP solve [us]"),
                    ),
                    column_shares=[3, 2, 2, 2],
                ),
                collapse_panels=True,
            )
        )
        self._log_static()
        self._tick = 0

    def _log_static(self) -> None:
        rr, rec, m = self._rr, self.rec, self.model
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/floor", rr.Boxes3D(half_sizes=[[3.0, 3.0, 0.001]], centers=[[0, 0, -0.001]],
                                           colors=[[200, 210, 220]]), static=True)
        for g in range(m.ngeom):
            body = int(m.geom_bodyid[g])
            if body == 0:
                continue
            path = f"{self._paths[body]}/geom_{g}"
            size, pos = m.geom_size[g], m.geom_pos[g].copy()
            quat_wxyz = m.geom_quat[g]
            quat = [quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]]
            color = (255 * m.geom_rgba[g, :3]).astype(np.uint8).tolist()
            kind = m.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                shape = rr.Boxes3D(half_sizes=[size], centers=[pos], quaternions=[quat], colors=[color],
                                   fill_mode="solid")
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, quat_wxyz)
                start = pos - rot.reshape(3, 3)[:, 2] * size[1]  # Rerun's capsule grows along +z from its origin
                shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[start],
                                      quaternions=[quat], colors=[color])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=[color], fill_mode="solid")
            else:
                continue
            rec.log(path, shape, static=True)
        for name, color in (("actual", [30, 30, 30]), ("reference", [220, 60, 60])):
            for part in ("base", "ee"):
                for a in AXES:
                    rec.log(f"/plots/{part}/{a}/{name}", rr.SeriesLines(colors=[color], names=[name]), static=True)

    def new_episode(self) -> None:
        """Mark an episode boundary (time restarts per episode on the `sim_time` timeline)."""
        self.rec.log("/events", self._rr.TextLog("episode start"))

    def log_tick(self, loop, record) -> None:
        """Log one control tick of a ClosedLoop (decimated)."""
        self._tick += 1
        if self._tick % self.every:
            return
        rr, rec, d = self._rr, self.rec, loop.sim.data
        rec.set_time("sim_time", duration=float(record.t))
        for b in self._bodies:
            q = d.xquat[b]
            rec.log(self._paths[b], rr.Transform3D(translation=d.xpos[b], quaternion=[q[1], q[2], q[3], q[0]]))
        for part, actual, reference in (("base", record.base, record.base_ref), ("ee", record.ee, record.ee_ref)):
            for i, a in enumerate(AXES):
                rec.log(f"/plots/{part}/{a}/actual", rr.Scalars(float(actual[i])))
                rec.log(f"/plots/{part}/{a}/reference", rr.Scalars(float(reference[i])))
        ee = loop.controller.dyn.ee_pos
        rec.log("/world/ee_force", rr.Arrows3D(origins=[ee], vectors=[record.ee_force * 0.005], colors=[[230, 120, 0]]))
        feet = loop.controller.dyn.foot_pos
        grf = record.control.ground_forces
        rec.log("/world/ground_forces", rr.Arrows3D(origins=feet, vectors=grf * 0.001, colors=[[40, 170, 60]]))
        for i, a in enumerate(AXES):
            rec.log(f"/plots/force/{a}", rr.Scalars(float(record.ee_force[i])))
        for leg, site in enumerate(FOOT_SITES):
            rec.log(f"/plots/contacts/{site}", rr.Scalars(float(loop.stance[leg]) + 1.5 * leg))
        solve = record.control.solve
        rec.log("/plots/qp/solve_us", rr.Scalars(float(solve.solve_time_us)))
        if record.control.fallback:
            rec.log("/events", rr.TextLog(f"QP fallback {record.control.fallback}: {solve.solver} {solve.status}",
                                          level="WARN"))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
