"""What a person sees of an env: an offscreen frame (rgb_array) or MuJoCo's viewer (human)."""

from __future__ import annotations

RENDER_MODES = ("rgb_array", "human")


class EnvRenderer:
    """Renders a simulation on demand; nothing is built until the first frame."""

    def __init__(self, sim, mode: str | None):
        self.sim, self.mode = sim, mode
        self._renderer = None
        self._camera = None
        self._viewer = None

    def render(self):
        if self.mode == "rgb_array":
            import mujoco

            if self._renderer is None:
                _load_triton_before_egl()
                self._renderer = mujoco.Renderer(self.sim.model, height=480, width=640)
                self._camera = mujoco.MjvCamera()
                self._camera.distance, self._camera.azimuth, self._camera.elevation = 3.0, 135.0, -20.0
            self._camera.lookat[:] = self.sim.base_position()
            self._renderer.update_scene(self.sim.data, self._camera)
            return self._renderer.render()
        if self.mode == "human":
            import mujoco.viewer

            if self._viewer is None:
                self._viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def _load_triton_before_egl() -> None:
    """Import triton (if installed) before the first EGL context.

    Mesa's EGL (llvmpipe) and triton, which torch's optimisers import, each carry an LLVM;
    importing triton after an EGL context exists segfaults the process (measured here:
    render, then create an SB3 model). In the other order both work.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401
