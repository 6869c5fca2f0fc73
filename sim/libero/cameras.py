"""The LIBERO world's cameras: agentview (RGB and instance segmentation) and eye-in-hand (RGB),
rendered from the cameras' copy of the scene (:mod:`sim.libero.decimate`) in the physics' pose.

Software rendering pays about 40-60 us for every geom drawn, even one outside the picture, so
before each picture the geoms whose bounding spheres lie outside a camera's view are moved to a
group it does not draw (the eye-in-hand camera sees a few of the scene's 47 geoms at a time).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.libero import scene
from sim.libero.decimate import COLLISION_GROUP, HIDDEN_GROUP, DecimateSettings, camera_model, copy_pose
from sim.render import CameraRenderer


class SceneCameras:
    """Both cameras of the LIBERO world at ``size`` x ``size``."""

    def __init__(self, physics: mujoco.MjModel, xml: str, size: int, geom_instance: np.ndarray,
                 settings: DecimateSettings = DecimateSettings(), shown_sites: tuple[int, ...] = ()):
        model, before, after = camera_model(xml, physics, settings)
        self.faces = (before, after)
        # no shadows, reflections or multisampling, buffers the size of the image
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = model.vis.global_.offheight = size
        model.mat_reflectance[:] = 0  # a reflective floor would draw the scene twice
        model.light_castshadow[:] = 0
        # sites are markers: only LIBERO's visual cues (a burner that glows when the stove is on,
        # its alpha toggled by LIBERO in the physics model) are drawn, as LIBERO's cameras show them
        self._sites = np.asarray(shown_sites, int)
        model.site_rgba[:, 3] = 0
        self.model, self.data = model, mujoco.MjData(model)
        self._groups = model.geom_group.copy()
        # geoms that may be culled: drawn ones with a finite bounding sphere (not the floor plane)
        self._cullable = np.flatnonzero((self._groups != COLLISION_GROUP) & (self._groups != HIDDEN_GROUP)
                                        & (model.geom_rbound > 0))
        # one GL context for both cameras (switching contexts costs more than a small picture)
        # a cue site is part of its object in the segmentation (the site's body's instance)
        site_instance = np.zeros(model.nsite, np.int16)
        for site in self._sites:
            body_geoms = np.flatnonzero(model.geom_bodyid == model.site_bodyid[site])
            site_instance[site] = geom_instance[body_geoms[0]] if len(body_geoms) else 0
        self.renderer = CameraRenderer(model, scene.AGENTVIEW, size, geom_instance, hidden_groups=(COLLISION_GROUP,),
                                       site_instance=site_instance)
        self._cam_ids = {scene.AGENTVIEW: model.camera(scene.AGENTVIEW).id,
                         scene.EYE_IN_HAND: model.camera(scene.EYE_IN_HAND).id}

    def _cull(self, camera: str) -> None:
        """Hide the cullable geoms outside ``camera``'s view (square images: one half-angle)."""
        m, d = self.model, self.data
        cam = self._cam_ids[camera]
        rot = d.cam_xmat[cam].reshape(3, 3)
        local = (d.geom_xpos[self._cullable] - d.cam_xpos[cam]) @ rot  # camera frame: looks along -z
        depth = -local[:, 2]
        r = m.geom_rbound[self._cullable]
        t = np.tan(np.deg2rad(m.cam_fovy[cam]) / 2)
        slack = r * np.sqrt(1 + t * t)  # a sphere touching a side plane
        inside = (depth + r > m.vis.map.znear) & (np.abs(local[:, 0]) <= depth * t + slack) \
            & (np.abs(local[:, 1]) <= depth * t + slack)
        groups = self._groups[self._cullable].copy()
        groups[~inside] = HIDDEN_GROUP
        m.geom_group[self._cullable] = groups

    def render(self, physics: mujoco.MjModel, pdata: mujoco.MjData, eye: bool = True):
        """``(agentview rgb, agentview segmentation, eye-in-hand rgb or None)`` of the physics now."""
        copy_pose(physics, pdata, self.model, self.data)
        self.model.site_rgba[self._sites] = physics.site_rgba[self._sites]
        self._cull(scene.AGENTVIEW)
        rgb, seg = self.renderer.render(self.data)
        eye_rgb = None
        if eye:
            self._cull(scene.EYE_IN_HAND)
            eye_rgb = self.renderer.render(self.data, segmentation=False, camera=self._cam_ids[scene.EYE_IN_HAND])[0]
        return rgb, seg, eye_rgb

    def close(self) -> None:
        self.renderer.close()
