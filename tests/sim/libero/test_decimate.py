"""The cameras' copy of a scene (sim.libero.decimate), on small scenes the tests write: fewer
faces and geoms drawn, the same bodies, joints and geom indices, the shapes where they were."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.libero.decimate import HIDDEN_GROUP, DecimateSettings, camera_model, cluster_vertices, copy_pose, simplify_mesh


def _sphere(n_lat: int = 30, n_lon: int = 40, radius: float = 0.05, unwelded: bool = True):
    """A UV sphere as LIBERO's meshes come: three vertices per face, a texture coordinate each."""
    th = np.linspace(0, np.pi, n_lat + 1)
    ph = np.linspace(0, 2 * np.pi, n_lon + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    v = radius * np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    uv = np.stack([P / (2 * np.pi), T / np.pi], -1).reshape(-1, 2)
    idx = np.arange((n_lat + 1) * (n_lon + 1)).reshape(n_lat + 1, n_lon + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    area = np.linalg.norm(np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]]), axis=1)
    faces = faces[area > 1e-12]  # the poles' degenerate triangles
    if unwelded:
        v, uv, faces = v[faces.reshape(-1)], uv[faces.reshape(-1)], np.arange(faces.size).reshape(-1, 3)
    return v, faces, uv


def _xml(tmp_path) -> str:
    v, f, uv = _sphere()
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[::8] = 255
    import cv2

    cv2.imwrite(str(tmp_path / "stripes.png"), tex)
    fmt = lambda a: " ".join(f"{x:.6g}" for x in np.asarray(a).ravel())  # noqa: E731
    return f"""
<mujoco>
  <compiler texturedir="{tmp_path}"/>
  <asset>
    <texture name="stripes" type="2d" file="stripes.png"/>
    <material name="striped" texture="stripes"/>
    <material name="grey" rgba="0.5 0.5 0.5 1"/>
    <material name="grey2" rgba="0.5 0.5 0.5 1"/>
    <mesh name="ball" vertex="{fmt(v)}" face="{fmt(f)}" texcoord="{fmt(uv)}"/>
    <mesh name="ball2" vertex="{fmt(v + [0.3, 0, 0])}" face="{fmt(f)}"/>
    <mesh name="ball3" vertex="{fmt(v * 0.5)}" face="{fmt(f)}"/>
  </asset>
  <worldbody>
    <light pos="0 0 2"/>
    <camera name="cam" pos="0 -0.6 0.25" xyaxes="1 0 0 0 0.1 1"/>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="thing" pos="0 0 0.2">
      <freejoint/>
      <geom name="collide" type="box" size="0.05 0.05 0.05" group="0"/>
      <geom name="textured" type="mesh" mesh="ball" material="striped" group="1" contype="0" conaffinity="0"/>
      <geom name="part_a" type="mesh" mesh="ball2" material="grey" group="1" contype="0" conaffinity="0"/>
      <geom name="part_b" type="mesh" mesh="ball3" material="grey2" pos="-0.2 0 0.1" euler="0.3 0 0.5"
            group="1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"""


def _world_box(m, d, g):
    i = m.geom_dataid[g]
    v = m.mesh_vert[m.mesh_vertadr[i]:m.mesh_vertadr[i] + m.mesh_vertnum[i]]
    w = v @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
    return w.min(0), w.max(0)


def test_simplify_mesh_keeps_the_shape_with_a_fraction_of_the_faces():
    v, f, uv = _sphere()
    v2, f2, uv2 = simplify_mesh(v, f, uv, f, target=300, seams=True)
    assert len(f2) <= 450 < len(f) and uv2.shape == (len(v2), 2)
    assert np.all((uv2 >= -1e-6) & (uv2 <= 1 + 1e-6))  # every coordinate is one the mesh had
    r = np.linalg.norm(v2, axis=1)
    assert r.max() < 0.054 and r.min() > 0.045  # still a sphere of radius 5 cm
    untextured = simplify_mesh(v, f, target=300)
    assert untextured[2] is None and len(untextured[1]) <= 450


def test_vertex_clustering_brings_down_a_mesh_of_separate_panels():
    """Quadric collapse keeps open borders; thousands of separate quads have nothing else."""
    rng = np.random.default_rng(0)
    corners = rng.uniform(-1, 1, (2000, 1, 3)) + np.array([[0, 0, 0], [0.02, 0, 0], [0.02, 0.02, 0], [0, 0.02, 0]])
    v = corners.reshape(-1, 3)
    q = np.arange(len(v)).reshape(-1, 4)
    f = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    v2, f2, _ = simplify_mesh(v, f, target=400)
    assert len(f2) <= 400 and v2.min() >= -1.0001 and v2.max() <= 1.0201
    v3, f3, uv3 = cluster_vertices(v, f, np.zeros((len(v), 2)), target=400)
    assert len(f3) <= 400 and len(uv3) == len(v3) and f3.max() < len(v3)


def test_camera_model_keeps_the_scene_and_draws_fewer_faces_and_geoms(tmp_path):
    xml = _xml(tmp_path)
    physics = mujoco.MjModel.from_xml_string(xml)
    model, before, after = camera_model(xml, physics, DecimateSettings(keep=0.1, min_faces=100, decimate_above=200))
    assert (model.nq, model.nbody, model.ngeom) == (physics.nq, physics.nbody, physics.ngeom)
    assert after < before / 3
    pd, d = mujoco.MjData(physics), mujoco.MjData(model)
    pd.qpos[:3] = [0.1, -0.2, 0.4]
    pd.qpos[3:7] = [np.cos(0.4), 0, np.sin(0.4), 0]
    mujoco.mj_forward(physics, pd)
    copy_pose(physics, pd, model, d)
    assert np.allclose(d.xpos, pd.xpos) and np.allclose(d.cam_xpos, pd.cam_xpos)
    # the two grey parts (two materials that look alike) are drawn as one geom, where they were
    a, b = physics.geom("part_a").id, physics.geom("part_b").id
    assert model.geom_group[b] == HIDDEN_GROUP and model.geom_group[a] == 1
    lo, hi = _world_box(model, d, a)
    plo = np.minimum(_world_box(physics, pd, a)[0], _world_box(physics, pd, b)[0])
    phi = np.maximum(_world_box(physics, pd, a)[1], _world_box(physics, pd, b)[1])
    assert np.abs(lo - plo).max() < 0.005 and np.abs(hi - phi).max() < 0.005
    t = physics.geom("textured").id
    assert model.mesh_texcoordnum[model.geom_dataid[t]] > 0  # the texture stays on
    assert np.abs(np.r_[_world_box(model, d, t)] - np.r_[_world_box(physics, pd, t)]).max() < 0.005
    # the collision geom is the physics' own
    c = physics.geom("collide").id
    assert model.geom_group[c] == 0 and np.allclose(model.geom_size[c], physics.geom_size[c])


@pytest.mark.parametrize("keep", [0.05, 0.3])
def test_camera_model_renders_the_same_picture_roughly(tmp_path, keep):
    from sim.render import CameraRenderer

    xml = _xml(tmp_path)
    physics = mujoco.MjModel.from_xml_string(xml)
    physics.vis.global_.offwidth = physics.vis.global_.offheight = 64
    model, _, _ = camera_model(xml, physics, DecimateSettings(keep=keep, min_faces=50, decimate_above=100))
    model.vis.global_.offwidth = model.vis.global_.offheight = 64
    pd, d = mujoco.MjData(physics), mujoco.MjData(model)
    mujoco.mj_forward(physics, pd)
    copy_pose(physics, pd, model, d)
    lut = np.arange(physics.ngeom, dtype=np.int16)
    r0 = CameraRenderer(physics, "cam", 64, lut, hidden_groups=(0,))
    seg0 = r0.render(pd)[1]
    r0.close()
    r1 = CameraRenderer(model, "cam", 64, lut, hidden_groups=(0,))
    seg1 = r1.render(d)[1]
    r1.close()
    thing0 = seg0 > physics.geom("floor").id
    thing1 = seg1 > physics.geom("floor").id
    iou = (thing0 & thing1).sum() / (thing0 | thing1).sum()
    assert thing0.sum() > 100 and iou > 0.9
