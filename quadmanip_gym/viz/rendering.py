"""What a person sees of a run: frames (rgb_array, rgb_array_list) and MuJoCo's viewer (human), with markers.

Markers are MuJoCo user-scene geoms, never bodies of the model, so the physics is untouched:
- the push, an arrow at the EE, `PUSH_SCALE` m per N;
- where the template puts the EE and the trunk, translucent spheres (each is the robot's point
  moved by the template's displacement minus the robot's, so the gap between a sphere and its
  point is the rendering error). The trunk's pair, its target and a small solid sphere on the
  trunk origin, is drawn `BASE_MARKER_LIFT` above both (inside the trunk it would be hidden);
- the ground reaction forces MuJoCo measures, arrows at the feet, `GROUND_FORCE_SCALE` m per N.

Frames are taken every 1 / fps of simulated time inside each env step (an env step is 0.5 s or a
gait cycle), so `gymnasium.utils.save_video.save_video(env.render(), ..., fps=env.metadata["render_fps"])`
in "rgb_array_list" mode writes a real-time video. Gymnasium's `RecordVideo` keeps one frame per
env step whatever the mode (it appends the last frame of each list), so its videos of these envs
are not real time (README, "What a person sees"). The human viewer is synced at the same rate,
paced to real time unless `realtime=False`; it warns once if the machine cannot keep up.

On Linux without a display, and without a MUJOCO_GL of the user's, frames render through EGL: the first
frame sets MUJOCO_GL=egl and has MuJoCo pick its GL backend again (it picked GLFW, which needs a display,
when it was imported). Importing the package changes nothing.
"""

from __future__ import annotations

import importlib
import os
import platform
import time
import warnings
from typing import NamedTuple

import numpy as np

RENDER_MODES = ("rgb_array", "rgb_array_list", "human")
WIDTH, HEIGHT = 640, 480
PUSH_RGBA = (1.0, 0.0, 1.0, 1.0)  # magenta
EE_TARGET_RGBA = (0.0, 0.9, 0.9, 0.5)  # cyan
BASE_TARGET_RGBA = (1.0, 0.8, 0.0, 0.5)  # amber
GROUND_FORCE_RGBA = (0.1, 0.75, 0.2, 1.0)  # green
PUSH_SCALE = 0.01  # [m/N]: a 50 N push is a 0.5 m arrow
GROUND_FORCE_SCALE = 0.0008  # [m/N]: a quarter of the robot's weight is a 0.2 m arrow
EE_TARGET_RADIUS, BASE_TARGET_RADIUS = 0.04, 0.06  # [m]
BASE_MARKER_LIFT = 0.35  # [m] above the trunk origin (the Gen3's shoulder is in the way below ~0.3 m)
_CAMERA = {"distance": 3.0, "azimuth": 135.0, "elevation": -20.0}


class Markers(NamedTuple):
    """What the markers show at one instant (world frame)."""

    ee: np.ndarray  # [m] the EE point, where the push acts
    push: np.ndarray  # [N] the push applied there
    ee_target: np.ndarray  # [m] where the template puts the EE
    base: np.ndarray  # [m] the trunk origin
    base_target: np.ndarray  # [m] where the template puts the trunk origin
    feet: np.ndarray  # (4, 3) [m] foot centres
    ground_forces: np.ndarray  # (4, 3) [N] the floor's force on each foot


def markers(sim, push: np.ndarray, base_offset: np.ndarray, ee_offset: np.ndarray) -> Markers:
    """The markers of `sim`'s current state; an offset is the template's displacement minus the robot's."""
    ee, base = sim.ee_position(), sim.base_position()
    return Markers(ee, np.asarray(push, dtype=float), ee + ee_offset, base, base + base_offset, sim.foot_centres(),
                   sim.foot_contact_forces())


def marker_shapes(m: Markers) -> tuple[list, list]:
    """What every view draws: spheres (centre, radius, rgba) of the EE target, the trunk target and the
    trunk origin, and arrows (start, vector, width, rgba) of the push, then the four ground forces."""
    lift = np.array([0.0, 0.0, BASE_MARKER_LIFT])
    spheres = [(m.ee_target, EE_TARGET_RADIUS, EE_TARGET_RGBA),
               (m.base_target + lift, BASE_TARGET_RADIUS, BASE_TARGET_RGBA),
               (m.base + lift, 0.3 * BASE_TARGET_RADIUS, (*BASE_TARGET_RGBA[:3], 1.0))]
    # The push is drawn ending at the EE, as if a hand pushed it there.
    arrows = [(m.ee - PUSH_SCALE * m.push, PUSH_SCALE * m.push, 0.02, PUSH_RGBA)]
    arrows += [(foot, GROUND_FORCE_SCALE * force, 0.012, GROUND_FORCE_RGBA)
               for foot, force in zip(m.feet, m.ground_forces)]
    return spheres, arrows


def add_markers(scene, m: Markers) -> None:
    """Append the markers to a `mujoco.MjvScene` (as many as fit in its `maxgeom`)."""
    import mujoco

    def new_geom(kind, size, pos, rgba):
        if scene.ngeom >= scene.maxgeom:
            return None
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, kind, np.asarray(size, float), np.asarray(pos, float), np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))
        geom.emission = 0.6  # keep the colours readable under any light
        geom.castshadow = 0
        scene.ngeom += 1
        return geom

    spheres, arrows = marker_shapes(m)
    for centre, radius, rgba in spheres:
        new_geom(mujoco.mjtGeom.mjGEOM_SPHERE, [radius] * 3, centre, rgba)
    for start, vector, width, rgba in arrows:
        if np.linalg.norm(vector) < 1e-3:
            continue
        geom = new_geom(mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), rgba)
        if geom is not None:
            start = np.asarray(start, float)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, width, start, start + vector)


def _track(camera, body_id: int) -> None:
    import mujoco

    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = body_id
    for key, value in _CAMERA.items():
        setattr(camera, key, value)


class EnvRenderer:
    """Renders a simulation in one of `RENDER_MODES` (nothing is built until the first frame).

    The loop that steps the simulation asks `due(t)` every tick and, when it is, hands the markers to
    `capture`; with no render mode `due` is always False, so an unrendered run pays one method call a tick.
    """

    def __init__(self, sim, mode: str | None, fps: float = 30.0, realtime: bool = True):
        if mode not in (None, *RENDER_MODES):
            raise ValueError(f"render_mode {mode!r} is not one of None, {', '.join(map(repr, RENDER_MODES))}")
        if not 1.0 <= fps <= 240.0:
            raise ValueError(f"render_fps must be in [1, 240] frames per simulated second, got {fps}")
        self.sim, self.mode, self.fps, self.realtime = sim, mode, float(fps), bool(realtime)
        self.frames: list[np.ndarray] = []  # rgb_array_list: since the last render() or restart
        self.real_time_factor = None  # human mode: simulated / wall seconds since the restart
        self._next = np.inf if mode is None else 0.0
        self._markers = None
        self._renderer = self._camera = self._viewer = None
        self._clock = None  # (wall, simulated) at the restart
        self._warned = False

    @property
    def opened(self) -> bool:
        """Whether it holds a GL context (the offscreen renderer) or a viewer window."""
        return self._renderer is not None or self._viewer is not None

    def due(self, t: float) -> bool:
        return t >= self._next - 1e-9

    def restart(self, t: float, m: Markers | None) -> None:
        """A new episode at simulated time t: drop the frames and take the first one."""
        if self.mode is None:
            return
        self.frames.clear()
        self._next, self._clock = t, None
        self.capture(t, m)

    def capture(self, t: float, m: Markers | None) -> None:
        """The frame of simulated time t (call when `due(t)`)."""
        self._next += 1.0 / self.fps
        self._markers = m
        if self.mode == "rgb_array_list":
            self.frames.append(self.frame())
        elif self.mode == "human":
            self._sync(t)

    def render(self):
        """Gymnasium's render(): a frame (rgb_array), the frames since the last call (rgb_array_list), or
        a viewer sync (human)."""
        if self.mode == "rgb_array":
            return self.frame()
        if self.mode == "rgb_array_list":
            frames, self.frames = self.frames, []
            return frames
        if self.mode == "human":
            self._sync(None)
        return None

    def frame(self, markers: bool = True) -> np.ndarray:
        """(HEIGHT, WIDTH, 3) uint8 of the current state, and the last markers unless `markers` is False."""
        import mujoco

        if self._renderer is None:
            _headless_gl()
            _load_triton_before_egl()
            self._renderer = mujoco.Renderer(self.sim.model, height=HEIGHT, width=WIDTH)
            self._camera = mujoco.MjvCamera()
            _track(self._camera, self.sim.base_body_id)
        self._renderer.update_scene(self.sim.data, self._camera)
        if markers and self._markers is not None:
            add_markers(self._renderer.scene, self._markers)
        return self._renderer.render()

    def _sync(self, t: float | None) -> None:
        import mujoco.viewer

        if self._viewer is None:
            self._viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            with self._viewer.lock():
                _track(self._viewer.cam, self.sim.base_body_id)
        with self._viewer.lock():
            self._viewer.user_scn.ngeom = 0
            if self._markers is not None:
                add_markers(self._viewer.user_scn, self._markers)
        self._viewer.sync()
        if t is not None:
            self._pace(t)

    def _pace(self, t: float) -> None:
        """Sleep until wall time catches up with simulated time; warn once if it falls 10 % behind."""
        now = time.perf_counter()
        if self._clock is None:
            self._clock = (now, t)
            return
        wall, simulated = now - self._clock[0], t - self._clock[1]
        if self.realtime and simulated > wall:
            time.sleep(simulated - wall)
            wall = simulated
        self.real_time_factor = simulated / max(wall, 1e-9)
        if self.realtime and not self._warned and simulated > 1.0 and self.real_time_factor < 0.9:
            self._warned = True
            warnings.warn(f"human mode runs at {self.real_time_factor:.2f}x real time: this machine cannot keep up",
                          RuntimeWarning, stacklevel=2)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def write_video(frames: list[np.ndarray], path, fps: float) -> None:
    """Frames to an .mp4 with moviepy, the writer Gymnasium's RecordVideo uses."""
    from pathlib import Path

    from quadmanip_gym.errors import require

    ImageSequenceClip = require("moviepy.video.io.ImageSequenceClip", "video", "writing a video").ImageSequenceClip
    if not frames:
        raise ValueError(f"no frames to write to {path}")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    clip = ImageSequenceClip(list(frames), fps=fps)
    clip.write_videofile(str(path), logger=None)
    clip.close()


def _headless_gl() -> None:
    """EGL for offscreen frames where nothing else can render: Linux, no display, no MUJOCO_GL set (as
    Gymnasium's MuJoCo renderer picks its backend when it renders, not at import)."""
    import mujoco

    if platform.system() != "Linux" or "MUJOCO_GL" in os.environ:
        return
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    os.environ["MUJOCO_GL"] = "egl"
    importlib.reload(importlib.import_module(mujoco.Renderer.__module__).gl_context)  # its GLContext, chosen again


def _load_triton_before_egl() -> None:
    """Import triton (if installed) before the first EGL context.

    Mesa's EGL (llvmpipe) and triton, which torch's optimisers import, each carry an LLVM;
    importing triton after an EGL context exists segfaults the process (measured here:
    render, then create an SB3 model). In the other order both work.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401
