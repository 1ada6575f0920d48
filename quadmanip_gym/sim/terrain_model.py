"""A terrain's geometry inside the MJCF, generated from its spec and seed (quadmanip_gym.terrain; no downloads).

* `slope`: the floor plane tilted, through the origin.
* `rough`: a heightfield of `SAMPLE_M` samples over `FIELD_X_M` x `FIELD_Y_M` (a 60 s walk at 0.3 m/s along +x,
  with room to turn); the floor plane under it catches a robot that leaves.
* `steps`: one box a cell over the same field, standing on the floor (vertical faces, exact box-sphere contacts: a
  heightfield's one-sample edges are steep thin prisms a foot sank into); a flat pad of `START_PAD_M` around the
  origin is the floor itself (a foot on a step's edge is no start).
* `slippery`: box patches `PATCH_PROUD_M` proud of the floor (a wet tile).
Boxes (steps, patches) have geom priority 1: a contact takes their friction, not the larger of the two.

The robot starts at the origin. The standing keyframe is posed on the terrain: the trunk tilted with the plane
fitted under the feet, each leg bent to its foot's ground (`terrain_model`).
"""

from __future__ import annotations

import json
from functools import lru_cache

import mujoco
import numpy as np

from controllers.ground import plane_through
from quadmanip_gym.sim.mjcf import STAND_KEY
from quadmanip_gym.terrain import Terrain, parse_terrain

FIELD_X_M, FIELD_Y_M = (-4.0, 22.0), (-4.0, 4.0)  # [m] the heightfields' and patches' extent
SAMPLE_M = 0.02  # [m] heightfield grid spacing
START_PAD_M = 1.0  # [m] half-width of the flat pad `steps` leaves around the origin
PATCH_PROUD_M = 0.005  # [m] a slippery patch's top above the floor (deeper than a foot sinks in)
TERRAIN_RGBA = (0.55, 0.5, 0.42, 1.0)
PATCH_RGBA = (0.35, 0.55, 0.8, 1.0)


class Ground:
    """A terrain's geometry, drawn from its seed: the heights a foot finds, and the geoms that make them."""

    def __init__(self, terrain: Terrain, floor_friction: float):
        self.terrain, self.floor_friction = terrain, float(floor_friction)
        self.grid = self._heightfield() if terrain.kind == "rough" else None  # (ny, nx) [m]
        # The steps' tops, cell by cell (heights; the first cell's indices, cell k spanning [k, k + 1) cell_m; 0 on the
        # pad and beyond the field)
        self._cell_tops = self._step_tops() if terrain.kind == "steps" else None
        # x0, x1, y0, y1, top [m], mu: the steps' cells or the slippery patches (none otherwise)
        if terrain.kind == "steps":
            self.boxes = self._cells()
        elif terrain.kind == "slippery":
            self.boxes = self._patches()
        else:
            self.boxes = np.zeros((0, 6))

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        nx = round((FIELD_X_M[1] - FIELD_X_M[0]) / SAMPLE_M) + 1
        ny = round((FIELD_Y_M[1] - FIELD_Y_M[0]) / SAMPLE_M) + 1
        return np.linspace(*FIELD_X_M, nx), np.linspace(*FIELD_Y_M, ny)

    def _heightfield(self) -> np.ndarray:
        t, rng = self.terrain, np.random.default_rng(self.terrain.seed)
        x, y = self._axes()
        grid = np.zeros((y.size, x.size))
        for _ in range(24):  # random plane waves, amplitude in proportion to the wavelength
            wavelength, angle, phase = rng.uniform(0.5, 2.0), rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi)
            k = 2 * np.pi / wavelength
            grid += wavelength * np.cos(k * (np.cos(angle) * x[None, :] + np.sin(angle) * y[:, None]) + phase)
        return grid * (t.amplitude_m / np.abs(grid).max())

    def _step_tops(self) -> tuple[np.ndarray, float, float]:
        """The steps: a cell's height uniform in [0, height_m], cells on the grid k * cell_m; the start pad and cells
        beyond the field are the floor (0)."""
        t, rng = self.terrain, np.random.default_rng(self.terrain.seed)
        ix = np.arange(np.floor(FIELD_X_M[0] / t.cell_m), np.floor(FIELD_X_M[1] / t.cell_m) + 1)
        iy = np.arange(np.floor(FIELD_Y_M[0] / t.cell_m), np.floor(FIELD_Y_M[1] / t.cell_m) + 1)
        heights = rng.uniform(0.0, t.height_m, (iy.size, ix.size))
        for r, c in np.ndindex(heights.shape):
            x0, x1, y0, y1 = self._cell_extent(ix[c], iy[r])
            on_pad = max(abs(x0), abs(x1)) <= START_PAD_M and max(abs(y0), abs(y1)) <= START_PAD_M
            if on_pad or x1 <= x0 or y1 <= y0:
                heights[r, c] = 0.0
        return heights, ix[0], iy[0]

    def _cell_extent(self, i: float, j: float) -> tuple[float, float, float, float]:
        """x0, x1, y0, y1 [m] of cell (i, j) (x in [i, i + 1) cell_m), clipped to the field."""
        cell = self.terrain.cell_m
        x0, x1 = np.clip(i * cell + np.array([0.0, cell]), *FIELD_X_M)
        y0, y1 = np.clip(j * cell + np.array([0.0, cell]), *FIELD_Y_M)
        return float(x0), float(x1), float(y0), float(y1)

    def _cells(self) -> np.ndarray:
        """One box a raised cell (the floor is the rest)."""
        tops, i0, j0 = self._cell_tops
        return np.array([(*self._cell_extent(i0 + c, j0 + r), tops[r, c], self.floor_friction)
                         for r, c in zip(*np.nonzero(tops))])

    def _patches(self) -> np.ndarray:
        t, rng = self.terrain, np.random.default_rng(self.terrain.seed)
        area = (FIELD_X_M[1] - FIELD_X_M[0]) * (FIELD_Y_M[1] - FIELD_Y_M[0])
        rows, covered = [], 0.0
        while covered < t.coverage * area:  # overlaps make the true share a little smaller
            sx, sy = rng.uniform(0.4, 1.5, 2)
            x0, y0 = rng.uniform(FIELD_X_M[0], FIELD_X_M[1] - sx), rng.uniform(FIELD_Y_M[0], FIELD_Y_M[1] - sy)
            rows.append((x0, x0 + sx, y0, y0 + sy, PATCH_PROUD_M, rng.uniform(*t.patch_friction)))
            covered += sx * sy
        return np.array(rows)

    def height(self, x, y) -> np.ndarray:
        """The ground's height [m] at world (x, y) (arrays broadcast): the plane, the field (bilinear between its
        samples) or the top of the box there (the floor's 0 between them)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        t = self.terrain
        if t.kind == "slope":
            a, h = np.radians(t.angle_deg), np.radians(t.heading_deg)
            return np.tan(a) * (x * np.cos(h) + y * np.sin(h))
        if self.grid is not None:
            fx = np.clip((x - FIELD_X_M[0]) / SAMPLE_M, 0, self.grid.shape[1] - 1.000001)
            fy = np.clip((y - FIELD_Y_M[0]) / SAMPLE_M, 0, self.grid.shape[0] - 1.000001)
            i, j = fy.astype(int), fx.astype(int)
            u, v = fx - j, fy - i
            g = self.grid
            return ((1 - v) * ((1 - u) * g[i, j] + u * g[i, j + 1]) + v * ((1 - u) * g[i + 1, j] + u * g[i + 1, j + 1]))
        if t.kind == "steps":  # the cell's top (the floor beyond the field)
            tops, i0, j0 = self._cell_tops
            c = np.floor((x - i0 * t.cell_m) / t.cell_m).astype(int)
            r = np.floor((y - j0 * t.cell_m) / t.cell_m).astype(int)
            inside = (x >= FIELD_X_M[0]) & (x <= FIELD_X_M[1]) & (y >= FIELD_Y_M[0]) & (y <= FIELD_Y_M[1])
            if inside.ndim == 0:  # one point (the fall check's, every tick): no array indexing
                return tops[r, c] if inside else np.float64(0.0)
            return np.where(inside, tops[np.clip(r, 0, tops.shape[0] - 1), np.clip(c, 0, tops.shape[1] - 1)], 0.0)
        x0, x1, y0, y1, top = self.boxes[:, :5].T  # every box at once: the point's axes against the boxes'
        inside = (x[..., None] >= x0) & (x[..., None] <= x1) & (y[..., None] >= y0) & (y[..., None] <= y1)
        return np.where(inside, top, 0.0).max(axis=-1, initial=0.0)

    def friction(self, x: float, y: float) -> float:
        """The Coulomb coefficient a foot finds at (x, y): a box's (a patch's, a step's), or the floor's."""
        for x0, x1, y0, y1, _, mu in self.boxes[::-1]:  # the last box written lies on top
            if x0 <= x <= x1 and y0 <= y <= y1:
                return float(mu)
        return self.floor_friction

    @property
    def floor_quat_wxyz(self) -> list[float]:
        """The floor plane's orientation (tilted on a slope, so that it rises along the heading)."""
        t = self.terrain
        if t.kind != "slope":
            return [1.0, 0.0, 0.0, 0.0]
        a, h = np.radians(t.angle_deg), np.radians(t.heading_deg)
        axis = np.array([-np.sin(h), np.cos(h), 0.0])  # tilting about it raises the plane along the heading
        return [float(np.cos(a / 2)), *(-np.sin(a / 2) * axis).tolist()]

    def sampled(self, every: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The heightfield's x, y axes and (ny, nx) heights [m], every `every`-th sample (to draw it)."""
        x, y = self._axes()
        return x[::every], y[::every], self.grid[::every, ::every]

    def write(self, spec: mujoco.MjSpec) -> None:
        """Shape the spec's floor and add the terrain's geoms to its world body."""
        floor = spec.geom("floor")
        floor.quat = self.floor_quat_wxyz
        if self.grid is not None:
            low, high = float(self.grid.min()), float(self.grid.max())
            floor.pos = [0.0, 0.0, low - 0.01]
            ny, nx = self.grid.shape
            rx, ry = (FIELD_X_M[1] - FIELD_X_M[0]) / 2, (FIELD_Y_M[1] - FIELD_Y_M[0]) / 2
            field = spec.add_hfield(name="terrain", nrow=ny, ncol=nx, size=[rx, ry, max(high - low, 1e-6), 0.05])
            field.userdata = ((self.grid - low) / max(high - low, 1e-6)).ravel().tolist()
            spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                                    pos=[sum(FIELD_X_M) / 2, sum(FIELD_Y_M) / 2, low], rgba=list(TERRAIN_RGBA),
                                    friction=[self.floor_friction, 0.005, 0.0001])
        steps = self.terrain.kind == "steps"
        for k, (x0, x1, y0, y1, top, mu) in enumerate(self.boxes):
            shade = 0.5 + 0.5 * (mu - 0.3) / 0.5  # lighter: more grip
            rgba = TERRAIN_RGBA if steps else (PATCH_RGBA[0] * shade, PATCH_RGBA[1] * shade, PATCH_RGBA[2], 1.0)
            spec.worldbody.add_geom(name=f"{'step' if steps else 'patch'}_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                    pos=[(x0 + x1) / 2, (y0 + y1) / 2, top / 2],
                                    size=[(x1 - x0) / 2, (y1 - y0) / 2, top / 2],
                                    friction=[mu, 0.005, 0.0001], priority=1, rgba=list(rgba))


@lru_cache(maxsize=8)
def ground_of(terrain: Terrain, floor_friction: float) -> Ground:
    """The terrain's geometry (drawn once per terrain and floor)."""
    return Ground(terrain, floor_friction)


@lru_cache(maxsize=8)
def _terrain_model(xml: str, terrain_json: str, foot_sites: tuple[str, ...], leg_joints: tuple[str, ...],
                   foot_radius: float, floor_friction: float) -> mujoco.MjModel:
    ground = ground_of(parse_terrain(json.loads(terrain_json)), floor_friction)
    spec = mujoco.MjSpec.from_string(xml)
    ground.write(spec)
    model = spec.compile()
    key = model.key(STAND_KEY)
    key.qpos[:] = _stand_on(model, ground, key.qpos.copy(), foot_sites, leg_joints, foot_radius)
    return model


def terrain_model(robot, terrain: Terrain) -> mujoco.MjModel:
    """The robot's MuJoCo model on this terrain, its standing keyframe posed on it (flat: the robot's own model)."""
    if terrain.kind == "flat":
        return robot.mj_model
    cfg = robot.config
    return _terrain_model(robot.xml, terrain.model_dump_json(), tuple(robot.foot_sites), tuple(cfg.leg_joints),
                          cfg.foot_radius, cfg.friction)


def _stand_on(model, ground: Ground, qpos: np.ndarray, foot_sites, leg_joints, radius: float) -> np.ndarray:
    """The standing keyframe on the ground: the trunk tilted and raised with the plane fitted to the ground under
    the nominal feet, then each leg's joints solved (damped least squares) to put its sphere where it stood on the
    flat floor (the centre of mass stays over the feet), on its own ground."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    sites = [model.site(s).id for s in foot_sites]
    feet = np.array([data.site_xpos[s] for s in sites])
    c, gx, gy = plane_through(np.column_stack([feet[:, :2], ground.height(feet[:, 0], feet[:, 1])]))
    normal = np.array([-gx, -gy, 1.0]) / np.sqrt(1 + gx * gx + gy * gy)
    tilt = np.zeros(4)
    axis = np.cross([0.0, 0.0, 1.0], normal)
    angle = np.arcsin(min(np.linalg.norm(axis), 1.0))
    mujoco.mju_axisAngle2Quat(tilt, axis / max(np.linalg.norm(axis), 1e-12), angle)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, tilt, qpos[3:7])
    qpos[3:7] = quat
    qpos[2] += c + gx * qpos[0] + gy * qpos[1]
    joints = [model.joint(name) for name in leg_joints]
    jac = np.zeros((3, model.nv))
    targets = np.column_stack([feet[:, :2], ground.height(feet[:, 0], feet[:, 1]) + radius / normal[2]])
    for leg, site in enumerate(sites):
        mine = joints[3 * leg : 3 * leg + 3]
        qadr, dadr = [int(j.qposadr[0]) for j in mine], [int(j.dofadr[0]) for j in mine]
        for _ in range(50):
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            error = targets[leg] - data.site_xpos[site]
            if np.abs(error).max() < 1e-7:
                break
            mujoco.mj_comPos(model, data)
            mujoco.mj_jacSite(model, data, jac, None, site)
            j = jac[:, dadr]
            qpos[qadr] += j.T @ np.linalg.solve(j @ j.T + 1e-8 * np.eye(3), error)
    return qpos


