"""Offscreen rendering of one camera as RGB plus instance segmentation, kept lean for the CPU.

``mujoco.Renderer`` allocates, flips and remaps on every call; at 128x128 that overhead is as large
as the rasterization itself.  This renderer updates the scene once per frame, renders it twice
(shaded, then with segmentation id colors) into preallocated buffers and maps scene-geom indices
to instance ids with one lookup.
"""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
# llvmpipe's worker threads cost more than they save on a 128x128 frame (measured 1.9 vs 2.9 ms)
os.environ.setdefault("LP_NUM_THREADS", "0")
import atexit  # noqa: E402
import importlib  # noqa: E402
import weakref  # noqa: E402

import mujoco  # noqa: E402


def _gl_context_class():
    """The offscreen GL context class named by MUJOCO_GL (egl unless set), even if mujoco's own
    backend was chosen earlier, e.g. because mujoco was imported before MUJOCO_GL was set."""
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend not in ("egl", "osmesa", "glfw"):
        raise RuntimeError(f"MUJOCO_GL={backend!r}: use egl (headless, default), osmesa or glfw")
    return importlib.import_module(f"mujoco.{backend}").GLContext

#: the renderers not yet closed, closed at exit while EGL is still loaded: left to the garbage
#: collector at interpreter shutdown, mujoco's GLContext.__del__ ran after its module was torn
#: down and printed a traceback after every program that rendered
_LIVE: "weakref.WeakSet[CameraRenderer]" = weakref.WeakSet()
_AT_EXIT = False


def _close_all() -> None:
    for r in list(_LIVE):
        try:
            r.close()
        except Exception:  # noqa: BLE001 - exit: whatever GL state is left, nothing to report to
            pass


class CameraRenderer:
    """Renders ``camera`` of ``model`` at ``size`` x ``size`` (or ``(width, height)``).

    ``frustum``, if set, is ``near -> (centre, half width, bottom, top)``: the projection of a
    calibrated camera's intrinsics (:mod:`track.robot`), in place of the model camera's ``fovy``."""

    frustum = None

    def __init__(self, model: mujoco.MjModel, camera: str, size: int | tuple[int, int], geom_instance: np.ndarray,
                 hidden_groups: tuple[int, ...] = (), site_instance: np.ndarray | None = None):
        W, H = (size, size) if isinstance(size, int) else size
        if W > model.vis.global_.offwidth or H > model.vis.global_.offheight:
            raise ValueError(f"image size {W}x{H} exceeds the model's offscreen buffer "
                             f"({model.vis.global_.offwidth}x{model.vis.global_.offheight})")
        self.model = model
        self.size = size
        self._gl = _gl_context_class()(W, H)
        global _AT_EXIT
        if not _AT_EXIT:  # after the first context: atexit runs it before mujoco's eglTerminate
            atexit.register(_close_all)
            _AT_EXIT = True
        _LIVE.add(self)
        self._make_current()
        self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._scene = mujoco.MjvScene(model, maxgeom=4 * model.ngeom + 50)
        self._opt = mujoco.MjvOption()
        for group in hidden_groups:  # e.g. robosuite's collision geoms (group 0)
            self._opt.geomgroup[group] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera = self._cam.fixedcamid = model.camera(camera).id
        self._rect = mujoco.MjrRect(0, 0, W, H)
        self._rgb = np.empty((H, W, 3), np.uint8)
        self._ids = np.empty((H, W, 3), np.uint8)
        self._geom_instance = geom_instance  # geom id -> instance id
        self._site_instance = site_instance  # site id -> instance id (a site drawn as part of an object)
        self._scene_lut = np.zeros(self._scene.maxgeom + 1, np.int16)

    def _make_current(self) -> None:
        # Always: another renderer being freed may have released this context.
        self._gl.make_current()

    def render(self, data: mujoco.MjData, segmentation: bool = True,
               camera: int | None = None, rgb: bool = True, depth: bool = False):
        """``(rgb (H, W, 3) uint8, segmentation (H, W) int16)`` of the current ``data``
        (segmentation None when not asked for, rgb None with ``rgb=False``: one pass instead of
        two), seen by this renderer's camera or by another fixed camera id (one GL context for
        several cameras). ``depth=True`` (with the segmentation) adds a third item: each pixel's
        depth along the camera's axis (H, W) float32, read from the segmentation pass."""
        self._make_current()
        self._cam.fixedcamid = self._camera if camera is None else camera
        scn = self._scene
        mujoco.mjv_updateScene(self.model, data, self._opt, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, scn)
        if self.frustum is not None:
            for eye in scn.camera:
                eye.frustum_center, eye.frustum_width, eye.frustum_bottom, eye.frustum_top = \
                    self.frustum(eye.frustum_near)
        if rgb:
            mujoco.mjr_render(self._rect, scn, self._ctx)
            mujoco.mjr_readPixels(self._rgb, None, self._rect, self._ctx)
        if not segmentation:
            return self._rgb[::-1].copy(), None
        scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        mujoco.mjr_render(self._rect, scn, self._ctx)
        zbuf = np.empty(self._ids.shape[:2], np.float32) if depth else None
        mujoco.mjr_readPixels(self._ids, zbuf, self._rect, self._ctx)
        scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        # id color = scene geom index + 1 (0 = background); fewer than 255 geoms fit in the red byte
        lut = self._scene_lut
        for i in range(scn.ngeom):
            g = scn.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[i + 1] = self._geom_instance[g.objid]
            elif g.objtype == mujoco.mjtObj.mjOBJ_SITE and self._site_instance is not None:
                lut[i + 1] = self._site_instance[g.objid]
            else:
                lut[i + 1] = 0
        ids = self._ids[::-1]
        if scn.ngeom < 255:
            seg = lut[ids[:, :, 0]]
        else:
            seg = lut[ids[:, :, 0].astype(np.int32) | (ids[:, :, 1].astype(np.int32) << 8)]
        out = (self._rgb[::-1].copy() if rgb else None), seg
        if depth:  # OpenGL's depth buffer (0..1, non-linear) to distance along the camera's axis
            near, far = scn.camera[0].frustum_near, scn.camera[0].frustum_far
            out += (near / (1.0 - zbuf[::-1] * (1.0 - near / far)),)
        return out

    def close(self) -> None:
        """Free the GL resources, with this renderer's own context current: freeing them under
        another live context would delete that context's framebuffer instead."""
        if getattr(self, "_gl", None) is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._gl = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: GL may already be gone
            pass
