"""Offscreen rendering of one camera, headless by default.

MuJoCo picks its OpenGL backend when ``mujoco`` is first imported, from ``MUJOCO_GL``; a user
who imported mujoco before this package, without a display, would get GLFW and no context.
This renderer picks the backend when it is created instead: ``MUJOCO_GL`` if set, else EGL
when there is no display, else GLFW.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np


def make_gl_context(width: int, height: int):
    backend = os.environ.get("MUJOCO_GL", "").lower()
    if backend == "egl" or (not backend and not os.environ.get("DISPLAY")):
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext(width, height)


class CameraRenderer:
    """Renders RGB frames of one named camera, drawing only the given geom groups."""

    def __init__(
        self, model: mujoco.MjModel, camera: str, width: int, height: int, geom_groups=None
    ):
        self._context = make_gl_context(width, height)
        self._context.make_current()
        self._model = model
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = model.camera(camera).id
        self._option = mujoco.MjvOption()
        if geom_groups is not None:
            self._option.geomgroup[:] = [int(g in geom_groups) for g in range(6)]
        self._perturb = mujoco.MjvPerturb()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        self._context.make_current()
        mujoco.mjv_updateScene(
            self._model, data, self._option, self._perturb, self._camera,
            mujoco.mjtCatBit.mjCAT_ALL, self._scene,
        )  # fmt: skip
        mujoco.mjr_render(self._rect, self._scene, self._mjr)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        # OpenGL frees objects by id in whichever context is current, and every context numbers
        # its objects alike: freed under another renderer's context, this one's buffers would
        # delete that renderer's, whose frames would then come out wrong. So free in our own.
        if self._mjr is not None:  # made after the context, and freed before it
            with self._context.as_current():
                self._mjr.free()
            self._mjr = None
        if self._context is not None:
            self._context.free()
            self._context = None

    def __del__(self) -> None:
        # An env dropped without close() must not free its buffers under another's context.
        if getattr(self, "_mjr", None) is not None:
            self.close()
