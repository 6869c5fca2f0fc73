"""A world's robot as a real robot's owner has it: a model file of the robot alone and the
calibration of the camera, for ``vis2plan track --robot-model ... --camera ...``
(``vis2plan world-files``).

The robot's bodies, joints and drawn geoms are copied out of the world's compiled model into a
new, self-contained MJCF (meshes inline, in their bodies' frames), so the file loads anywhere
without the world's assets. Only what a robot's URDF would say is kept: no objects, no scene, no
simulator state; the camera file (:mod:`track.robot`) is the world camera's intrinsics and pose.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

ROBOT_FILE = "robot.xml"
CAMERA_FILE = "camera.json"


def robot_mjcf(model, data, geoms, name: str = "robot", flip_joints: tuple[str, ...] = (), occluders=()) -> str:
    """The MJCF text of the bodies holding ``geoms`` (ids in the compiled ``model``, posed as in
    ``data``, with every
    body up to the world), their joints and those geoms. A joint in ``flip_joints`` is written with
    its axis and range negated, so that its position is the negative of the model's (a dataset
    that records a finger as robosuite does, closing towards negative). ``occluders``: geoms of
    the fixed scene that hide part of the robot in every pose (the table its mount stands in),
    written in the world body in group :data:`track.robot.OCCLUDER_GROUP`: drawn, never robot."""
    import mujoco

    from track.robot import OCCLUDER_GROUP

    geoms = sorted(int(g) for g in geoms)
    keep = set()
    for g in geoms:
        b = int(model.geom_bodyid[g])
        while b > 0:
            keep.add(b)
            b = int(model.body_parentid[b])
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    made = {0: spec.worldbody}
    by_body: dict[int, list[int]] = {}
    for g in geoms:
        by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
    for b in sorted(keep):  # a parent's id is smaller than its children's
        body = made[int(model.body_parentid[b])].add_body(name=model.body(b).name or f"body{b}",
                                                          pos=model.body_pos[b].tolist(), quat=model.body_quat[b].tolist())
        # the pose alone is rendered: an inertia keeps the compiler from asking for masses
        body.mass, body.inertia, body.explicitinertial = 0.1, [1e-4, 1e-4, 1e-4], True
        made[b] = body
        for j in range(model.njnt):
            if int(model.jnt_bodyid[j]) != b:
                continue
            jname = model.joint(j).name or f"joint{j}"
            sign = -1.0 if jname in flip_joints else 1.0
            kind = int(model.jnt_type[j])
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                body.add_freejoint(name=jname)
                continue
            lo, hi = sorted(sign * model.jnt_range[j])
            body.add_joint(name=jname, type=mujoco.mjtJoint(kind), axis=(sign * model.jnt_axis[j]).tolist(),
                           pos=model.jnt_pos[j].tolist(), range=[float(lo), float(hi)],
                           limited=mujoco.mjtLimited.mjLIMITED_TRUE if model.jnt_limited[j] else mujoco.mjtLimited.mjLIMITED_FALSE)
        for g in by_body.get(b, []):
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, model.geom_quat[g])
            _add_geom(spec, body, model, g, model.geom_pos[g], rot.reshape(3, 3))
    for g in occluders:  # in the world's frame, where they stand now
        _add_geom(spec, spec.worldbody, model, int(g), data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3),
                  OCCLUDER_GROUP)
    return spec.to_xml()


def _add_geom(spec, body, model, g: int, pos: np.ndarray, rot: np.ndarray, group: int = 1) -> None:
    """Geom ``g`` of ``model`` into ``body`` at ``pos``, ``rot`` (in the body's frame)."""
    import mujoco

    mat = int(model.geom_matid[g])
    rgba = (model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]).tolist()
    common = dict(name=model.geom(g).name or f"geom{g}", rgba=rgba, contype=0, conaffinity=0, group=group)
    if int(model.geom_type[g]) != mujoco.mjtGeom.mjGEOM_MESH:
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
        body.add_geom(type=mujoco.mjtGeom(int(model.geom_type[g])), size=model.geom_size[g].tolist(),
                      pos=list(map(float, pos)), quat=quat.tolist(), **common)
        return
    # the compiled mesh, carried into its body's frame: the file needs no mesh of its own frame
    i = int(model.geom_dataid[g])
    va, fa = model.mesh_vertadr[i], model.mesh_faceadr[i]
    v = model.mesh_vert[va:va + model.mesh_vertnum[i]].astype(np.float64)
    f = model.mesh_face[fa:fa + model.mesh_facenum[i]]
    v = v @ np.asarray(rot).T + np.asarray(pos)
    mesh = spec.add_mesh()
    mesh.name = f"{common['name']}_mesh"
    mesh.uservert = v.astype(np.float32).ravel().tolist()
    mesh.userface = np.asarray(f, np.int32).ravel().tolist()
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # thin parts have no volume
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name, **common)


def write_robot_files(out: str | os.PathLike, xml: str, camera) -> tuple[Path, Path]:
    """``out/robot.xml`` and ``out/camera.json``; each written whole (a temporary file renamed)."""
    from sim.files import replacing

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    robot, cam = out / ROBOT_FILE, out / CAMERA_FILE
    with replacing(robot) as tmp:
        Path(tmp).write_text(xml)
    with replacing(cam) as tmp:
        camera.save(tmp)
    return robot, cam
