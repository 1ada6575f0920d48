"""Stream a run to Rerun: the robot in 3D, base and EE actual vs reference, forces, contacts, the QP.

Modes: "spawn" (start a viewer), "connect" or "connect:URL" (a running viewer, e.g.
rerun+http://127.0.0.1:9876/proxy), "save:PATH.rrd" (a file; what `quadmanip demo` does by
default, so it runs headless). Logging is decimated (`every` ticks) and buffered into
columns; a loop without a logger pays nothing.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from controllers.state import quat_wxyz_to_matrix
from quadmanip_gym.errors import UserError
from quadmanip_gym.sim.robot import Robot
from quadmanip_gym.viz.rendering import Markers, marker_shapes, markers

AXES = "xyz"
# The markers' entities and their rows of rendering.marker_shapes's spheres and arrows.
SPHERE_ENTITIES = (("/world/targets/ee", slice(0, 1)), ("/world/targets/base", slice(1, 3)))
ARROW_ENTITIES = (("/world/ee_force", slice(0, 1)), ("/world/ground_forces", slice(1, 5)))


class RerunLogger:
    """One recording of a closed loop.

    Args:
        robot: the generated model (for the primitive shapes of its bodies).
        mode: "spawn", "connect[:URL]" or "save:PATH".
        app_id: the recording's application id.
        every: log every this many control ticks (10: 100 Hz at 1 kHz control).
        episodes_every: log every this many episodes (1: all). A logged 4 s Stance episode writes about
            1.5 MB of file (measured, NOTES.md session 12), so long runs log a few.
    """

    def __init__(self, robot: Robot, mode: str, app_id: str = "quadmanip", every: int = 10, episodes_every: int = 1):
        import rerun as rr

        self._rr = rr
        self.every, self.episodes_every = int(every), int(episodes_every)
        if self.every < 1:
            raise ValueError(f"every must be >= 1 tick, got {every}")
        if self.episodes_every < 1:
            raise ValueError(f"episodes_every must be >= 1 episode, got {episodes_every}")
        self.episode = 0  # episodes started (new_episode), the first one included
        self.logging = True
        self.rec = _recording(rr, app_id, mode)
        self.model = robot.mj_model
        self._index, self._feet = index, feet = robot.index, robot.foot_sites
        # Constant lines drawn in each arm joint's panel: +-qd_max, and q_min / q_max where the joint has a range.
        speed_limits = robot.velocity_limits[index.n_leg_joints :]  # ctrl order
        self._limit_lines = []  # (path, value, label, colour)
        for k in range(index.n_arm_joints):
            path, joint = f"/plots/arm/joint_{k + 1}", self.model.dof_jntid[index.arm_v.start + k]
            self._limit_lines += [(f"{path}/qd_max", speed_limits[k], "+qd_max", [220, 60, 60]),
                                  (f"{path}/qd_min", -speed_limits[k], "-qd_max", [220, 60, 60])]
            if self.model.jnt_limited[joint]:
                lo, hi = self.model.jnt_range[joint]
                self._limit_lines += [(f"{path}/q_min", lo, "q_min", [120, 160, 230]),
                                      (f"{path}/q_max", hi, "q_max", [120, 160, 230])]
        self._bodies = list(range(1, self.model.nbody))
        self._paths = {b: f"/world/robot/{self.model.body(b).name}" for b in self._bodies}
        self.rec.send_blueprint(_blueprint(robot.config.name, index.n_arm_joints))
        self._ground = None  # the ground last logged (None: the flat floor)
        self._log_static()
        self._tick = 0
        # Logged ticks per batch of columns: a viewer shows a batch when it arrives (50: every 0.5 s of robot time
        # at the default rate); a file has no one waiting, and a send's cost is mostly per call, not per row.
        self.flush_every = 500 if mode.startswith("save:") else 50
        self._buffer = {"t": [], "pos": [], "quat": [], "scalars": [],
                        "marker_t": [], "spheres": [], "arrows": []}  # markers: at a fifth of the ticks logged
        self._scalar_paths = (
            [f"/plots/{part}/{a}/{kind}" for part, kind in
             (("base", "actual"), ("base", "reference"), ("ee", "actual"), ("ee", "reference")) for a in AXES]
            + [f"/plots/force/{a}" for a in AXES] + [f"/plots/contacts/{s}" for s in feet] + ["/plots/qp/solve_us"]
            + [f"/plots/arm/joint_{k + 1}/{kind}" for kind in ("q", "qd") for k in range(index.n_arm_joints)]
        )

    def _log_static(self) -> None:
        rr, rec, m = self._rr, self.rec, self.model
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.log_ground(None)
        for g in range(m.ngeom):
            body = int(m.geom_bodyid[g])
            if body == 0 or m.geom_group[g] > 2:  # the world, or a primitive hidden under a visual mesh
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
                start = pos - quat_wxyz_to_matrix(quat_wxyz)[:, 2] * size[1]  # Rerun's capsule grows along +z from its origin
                shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[start],
                                      quaternions=[quat], colors=[color])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=[color], fill_mode="solid")
            elif kind == mujoco.mjtGeom.mjGEOM_MESH:  # MuJoCo's compiled vertices, in the geom's frame
                mesh = int(m.geom_dataid[g])
                v0, f0 = m.mesh_vertadr[mesh], m.mesh_faceadr[mesh]
                rec.log(path, rr.Transform3D(translation=pos, quaternion=quat), static=True)
                shape = rr.Mesh3D(vertex_positions=m.mesh_vert[v0 : v0 + m.mesh_vertnum[mesh]],
                                  triangle_indices=m.mesh_face[f0 : f0 + m.mesh_facenum[mesh]], albedo_factor=color)
            else:
                continue
            rec.log(path, shape, static=True)
        # The markers' sizes and colours are constants: logged once; their places are sent in columns (_flush).
        zero = np.zeros(3)
        spheres, arrows = marker_shapes(Markers(zero, zero, zero, zero, zero, np.zeros((4, 3)), np.zeros((4, 3))))
        for path, rows in SPHERE_ENTITIES:
            rec.log(path, rr.Ellipsoids3D.from_fields(half_sizes=[[r] * 3 for _, r, _ in spheres[rows]],
                                                      colors=[_rgb(c) for _, _, c in spheres[rows]],
                                                      fill_mode="solid"), static=True)
        for path, rows in ARROW_ENTITIES:
            rec.log(path, rr.Arrows3D.from_fields(colors=[_rgb(a[3]) for a in arrows[rows]]), static=True)
        for k in range(self._index.n_arm_joints):
            path = f"/plots/arm/joint_{k + 1}"
            rec.log(f"{path}/q", rr.SeriesLines(colors=[[30, 90, 200]], names=["q [rad]"]), static=True)
            rec.log(f"{path}/qd", rr.SeriesLines(colors=[[30, 30, 30]], names=["qd [rad/s]"]), static=True)
        for path, _, label, color in self._limit_lines:
            rec.log(path, rr.SeriesLines(colors=[color], names=[label], widths=[0.5]), static=True)
        for name, color in (("actual", [30, 30, 30]), ("reference", [220, 60, 60])):
            for part in ("base", "ee"):
                for a in AXES:
                    rec.log(f"/plots/{part}/{a}/{name}", rr.SeriesLines(colors=[color], names=[name]), static=True)

    def log_ground(self, ground) -> None:
        """The ground under the robot (a quadmanip_gym.sim.terrain_model.Ground, or None: the flat floor), static:
        a plane as a thin box (tilted on a slope), a heightfield as a mesh every 10 cm, steps and slippery patches
        as boxes."""
        rr, rec = self._rr, self.rec
        rec.log("/world/terrain", rr.Clear(recursive=True), static=True)
        floor = {"half_sizes": [[3.0, 3.0, 0.001]], "centers": [[0, 0, -0.001]], "colors": [[200, 210, 220]]}
        if ground is not None and ground.terrain.kind == "slope":
            quat = ground.floor_quat_wxyz
            floor |= {"half_sizes": [[20.0, 20.0, 0.001]], "quaternions": [[*quat[1:], quat[0]]]}
        rec.log("/world/floor", rr.Boxes3D(**floor), static=True)
        if ground is None:
            return
        if ground.grid is not None:
            x, y, z = ground.sampled(every=5)
            vertices = np.column_stack([np.repeat(x[None, :], y.size, 0).ravel(), np.repeat(y, x.size), z.ravel()])
            i = np.arange((y.size - 1) * x.size).reshape(y.size - 1, x.size)[:, :-1].ravel()
            faces = np.concatenate([np.column_stack([i, i + 1, i + x.size]), np.column_stack([i + 1, i + 1 + x.size, i + x.size])])
            shade = (z.ravel() - z.min()) / max(np.ptp(z), 1e-9)
            colors = (np.column_stack([140 + 60 * shade, 128 + 50 * shade, 100 + 40 * shade])).astype(np.uint8)
            rec.log("/world/terrain/field", rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces,
                                                      vertex_colors=colors), static=True)
        if len(ground.boxes):  # the steps' cells (shaded by height) or the slippery patches (lighter: more grip)
            x0, x1, y0, y1, top, mu = ground.boxes.T
            steps = ground.terrain.kind == "steps"
            shade = top / max(top.max(), 1e-9) if steps else (mu - 0.3) / 0.5
            colors = np.column_stack([140 + 60 * shade, 128 + 50 * shade, 100 + 40 * shade]) if steps else \
                np.column_stack([np.full(len(mu), 60), np.full(len(mu), 110), 150 + 100 * shade])
            rec.log(f"/world/terrain/{'steps' if steps else 'patches'}", rr.Boxes3D(
                centers=np.column_stack([(x0 + x1) / 2, (y0 + y1) / 2, top / 2]),
                half_sizes=np.column_stack([(x1 - x0) / 2, (y1 - y0) / 2, top / 2]),
                colors=colors.astype(np.uint8), fill_mode="solid"), static=True)

    def new_episode(self, ground=None) -> None:
        """Mark an episode boundary (time restarts per episode on the `sim_time` timeline); only every
        `episodes_every`-th episode is logged. Its `ground` (log_ground) is sent when it differs from the last."""
        self._flush()
        self.episode += 1
        self.logging = (self.episode - 1) % self.episodes_every == 0
        if self.logging and ground is not self._ground:
            self._ground = ground
            self.log_ground(ground)
        if self.logging:
            self.rec.set_time("sim_time", duration=0.0)  # where the episode's time starts
            self.rec.log("/events", self._rr.TextLog(f"episode {self.episode} start"))

    def log_tick(self, loop, record, offsets=None) -> None:
        """Log one control tick of a ClosedLoop (decimated; buffered and sent in columns). The template's
        targets are drawn at the robot's points moved by `offsets` = (base, EE) template displacement minus
        the robot's (default: the record's own template)."""
        if not self.logging:
            return
        self._tick += 1
        if self._tick % self.every:
            return
        d, buf = loop.sim.data, self._buffer
        buf["t"].append(float(record.t))
        buf["pos"].append(d.xpos[1:].copy())
        buf["quat"].append(d.xquat[1:, [1, 2, 3, 0]].copy())  # MuJoCo w,x,y,z -> Rerun x,y,z,w
        buf["scalars"].append(np.concatenate([
            record.base, record.base_ref, record.ee, record.ee_ref, record.push,  # the force that acted
            np.asarray(loop.stance, dtype=float) + 1.5 * np.arange(4), [record.control.solve.solve_time_us],
            d.qpos[self._index.arm_q], d.qvel[self._index.arm_v],
        ]))
        if len(buf["t"]) % 5 == 1:  # markers at a fifth of the rate: they are drawn, not plotted
            base_offset, ee_offset = offsets if offsets is not None else (record.base_ref - record.base,
                                                                          record.ee_ref - record.ee)
            spheres, arrows = marker_shapes(markers(loop.sim, record.push, base_offset, ee_offset))
            buf["marker_t"].append(float(record.t))
            buf["spheres"].append([centre for centre, _, _ in spheres])
            buf["arrows"].append([(start, vector) for start, vector, _, _ in arrows])
        if record.control.fallback:
            solve = record.control.solve
            self.rec.set_time("sim_time", duration=float(record.t))
            self.rec.log("/events", self._rr.TextLog(
                f"QP fallback {record.control.fallback}: {solve.solver} {solve.status}", level="WARN"))
        if len(buf["t"]) >= self.flush_every:
            self._flush()

    def _flush(self) -> None:
        buf = self._buffer
        if not buf["t"]:
            return
        rr, rec = self._rr, self.rec
        times = [rr.TimeColumn("sim_time", duration=buf["t"])]
        pos, quat = np.array(buf["pos"]), np.array(buf["quat"])
        for i, b in enumerate(self._bodies):
            rec.send_columns(self._paths[b], indexes=times,
                             columns=rr.Transform3D.columns(translation=pos[:, i], quaternion=quat[:, i]))
        scalars = np.array(buf["scalars"])
        for j, path in enumerate(self._scalar_paths):
            rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=scalars[:, j]))
        n = len(buf["t"])
        for path, value, _, _ in self._limit_lines:
            rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=np.full(n, value)))
        if buf["marker_t"]:
            times, m = [rr.TimeColumn("sim_time", duration=buf["marker_t"])], len(buf["marker_t"])  # marker ticks
            spheres, arrows = np.array(buf["spheres"]), np.array(buf["arrows"])  # (m, 3, 3), (m, 5, 2, 3)
            for path, rows in SPHERE_ENTITIES:
                columns = rr.Ellipsoids3D.columns(centers=spheres[:, rows].reshape(-1, 3))
                rec.send_columns(path, indexes=times, columns=columns.partition([rows.stop - rows.start] * m))
            for path, rows in ARROW_ENTITIES:
                columns = rr.Arrows3D.columns(origins=arrows[:, rows, 0].reshape(-1, 3),
                                              vectors=arrows[:, rows, 1].reshape(-1, 3))
                rec.send_columns(path, indexes=times, columns=columns.partition([rows.stop - rows.start] * m))
        for key in buf:
            buf[key].clear()

    def close(self) -> None:
        self._flush()
        self.rec.flush()
        self.rec.disconnect()


def _rgb(rgba) -> list[int]:
    """A marker colour as Rerun's 0-255 RGBA."""
    return [round(255 * c) for c in rgba]


def _recording(rr, app_id: str, mode: str):
    """A Rerun recording stream for `mode`: spawn | connect[:URL] | save:PATH.rrd."""
    rec = rr.RecordingStream(app_id)
    kind, _, target = mode.partition(":")
    if kind == "save":
        if not target:
            raise UserError("rerun mode 'save' needs a path: save:PATH.rrd")
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        rec.save(target)
    elif kind == "spawn":
        rec.spawn()
    elif kind == "connect":
        rec.connect_grpc(target) if target else rec.connect_grpc()
    else:
        raise UserError(f"rerun mode {mode!r}: use 'spawn', 'connect', 'connect:URL' or 'save:PATH.rrd'")
    return rec


def _blueprint(robot: str, n_arm_joints: int):
    """The viewer's layout: the 3D robot with the x/y/z traces, force, contacts and solve time; the arm's joints."""
    import rerun.blueprint as rrb

    overview = rrb.Horizontal(
        rrb.Spatial3DView(origin="/world", name="robot"),
        rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/base/{a}", name=f"base {a} [m]") for a in AXES]),
        rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/ee/{a}", name=f"EE {a} [m]") for a in AXES]),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/plots/force", name="EE force [N]"),
            rrb.TimeSeriesView(origin="/plots/contacts", name="stance"),
            rrb.TimeSeriesView(origin="/plots/qp", name="QP solve [us]"),
        ),
        column_shares=[3, 2, 2, 2],
        name="rendering",
    )
    joints = rrb.Grid(*[rrb.TimeSeriesView(origin=f"/plots/arm/joint_{k + 1}",
                                           name=f"{robot} arm joint {k + 1}: q [rad], qd [rad/s], limits")
                        for k in range(n_arm_joints)], name="arm joints")
    return rrb.Blueprint(rrb.Tabs(overview, joints), collapse_panels=True)
