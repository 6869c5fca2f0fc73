"""A copy of a scene for the cameras only, with simplified visual meshes.

LIBERO's KITCHEN_SCENE9 has about 395k mesh faces (the kitchen background, the Panda's links, the
bowl), and software rendering pays for every one of them on every frame, about 30 ms per camera
pass at 128x128.  The cameras get a second model of the same scene in which every visual mesh
above ``decimate_above`` faces is simplified by quadric edge collapse (``fast_simplification``)
to ``keep`` of its faces.  Physics never sees it: the world steps its own, untouched model and
copies the pose (``qpos``, mocap) into this one before a picture, so contacts, grasps and the
predicates are exactly LIBERO's.  Meshes only collision geoms use are left alone (the cameras
hide collision geoms).

A textured mesh keeps its texture: vertices are welded by position *and* texture coordinate, so
texture seams stay borders that the simplification keeps, and every vertex left keeps the
coordinate it had.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: robosuite's geom groups: 0 collision, 1 visual
COLLISION_GROUP = 0
#: where the cameras' copy puts geoms drawn as part of another (cameras show groups 0-2)
HIDDEN_GROUP = 5


@dataclass(frozen=True)
class DecimateSettings:
    """How far the cameras' copy of a scene simplifies its visual meshes."""

    keep: float = 0.02  # share of a mesh's faces kept
    min_faces: int = 150  # never fewer (small parts keep their shape)
    decimate_above: int = 250  # meshes with fewer faces are copied as they are
    #: keep texture seams (exact texture coordinates) in meshes with fewer faces than this; larger
    #: ones weld across seams, each vertex left keeping one of its coordinates
    seams_below: int = 5000
    #: 2-D textures larger than this on a side are downsampled (a 128 px image samples a coarse
    #: mipmap level of a 4096 px texture anyway)
    texture_max: int = 512
    #: meshes of bodies whose names start with one of these (the task objects, seen up close by
    #: the eye-in-hand camera) keep at least ``detail_faces``
    detail_bodies: tuple[str, ...] = ()
    detail_faces: int = 2000


def _weld(verts: np.ndarray, faces: np.ndarray, uv: np.ndarray | None, face_uv: np.ndarray | None,
          seams: bool = True):
    """One vertex per distinct position (and texture coordinate, with ``seams``): LIBERO's meshes
    come with three vertices per face, which quadric simplification could not collapse."""
    corners = faces.reshape(-1)
    pos = verts[corners]
    if uv is None:
        uniq, first, inverse = np.unique(np.round(pos, 6), axis=0, return_index=True, return_inverse=True)
        return pos[first], inverse.reshape(-1, 3).astype(np.int64), None
    tex = uv[face_uv.reshape(-1)]
    key = np.hstack([pos, tex]) if seams else pos
    uniq, first, inverse = np.unique(np.round(key, 6), axis=0, return_index=True, return_inverse=True)
    return pos[first], inverse.reshape(-1, 3).astype(np.int64), tex[first]


def simplify_mesh(verts: np.ndarray, faces: np.ndarray, uv: np.ndarray | None = None,
                  face_uv: np.ndarray | None = None, target: int = 300, seams: bool = True):
    """``(vertices, faces, uv or None)`` of a mesh simplified to about ``target`` faces."""
    import fast_simplification

    v, f, tex = _weld(np.asarray(verts, np.float64), np.asarray(faces), uv, face_uv, seams)
    if len(f) <= target:
        return v, f, tex
    v2, f2, collapses = fast_simplification.simplify(v, f, target_reduction=1.0 - target / len(f),
                                                     return_collapses=True)
    if tex is not None:
        # replaying the collapses maps every welded vertex to the one it became; a vertex left
        # takes the texture coordinate of the welded vertices mapped to it (the same, or nearly)
        _, _, mapping = fast_simplification.replay_simplification(v, f, collapses)
        tex2 = np.zeros((len(v2), 2))
        tex2[mapping] = tex
        tex = tex2
    if len(f2) > 1.5 * target:  # borders everywhere: quadric collapse stopped early
        return cluster_vertices(v2, f2, tex, target)
    return v2, f2, tex


def cluster_vertices(verts: np.ndarray, faces: np.ndarray, uv: np.ndarray | None, target: int):
    """Vertex clustering (Rossignac and Borrel): vertices merged per cell of a grid, coarser until
    at most ``target`` faces are left.  For meshes quadric collapse cannot bring down (many open
    borders, e.g. a background made of thousands of separate panels); each cell keeps the
    position and texture coordinate of one of its vertices."""
    lo, hi = verts.min(0), verts.max(0)
    cells = 256
    while True:
        size = max(float((hi - lo).max()) / cells, 1e-9)
        key = np.floor((verts - lo) / size).astype(np.int64)
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        f = inverse.reshape(-1)[faces]
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        f = np.unique(f, axis=0)
        if len(f) <= target or cells <= 4:
            used, f = np.unique(f, return_inverse=True)
            keep = first[used]
            return verts[keep], f.reshape(-1, 3), (uv[keep] if uv is not None else None)
        cells //= 2


def _mesh_frame(model: mujoco.MjModel, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The rotation and offset that take mesh ``i``'s compiled vertices back to the frame of its
    source file (MuJoCo centres a mesh when it compiles it; the spec's geoms are placed for the
    file's frame)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.mesh_quat[i])
    return rot.reshape(3, 3), model.mesh_pos[i].copy()


def camera_model(xml: str, physics: mujoco.MjModel, settings: DecimateSettings = DecimateSettings()):
    """The cameras' copy of the scene ``xml`` (as ``physics`` was compiled from it): the same
    bodies, joints and geoms, its visual meshes simplified.  Returns ``(model, faces before,
    faces after)``."""
    spec = mujoco.MjSpec.from_string(xml)
    visual = {int(physics.geom_dataid[g]) for g in range(physics.ngeom)
              if physics.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and physics.geom_group[g] != COLLISION_GROUP}
    before = after = 0
    simplified: dict[int, tuple] = {}  # mesh id -> (vertices in its file frame, faces, uv)
    detailed = {int(physics.geom_dataid[g]) for g in range(physics.ngeom)
                if physics.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
                and physics.body(physics.geom_bodyid[g]).name.startswith(settings.detail_bodies or ("\0",))}
    for i in sorted(visual):
        n = int(physics.mesh_facenum[i])
        least = settings.detail_faces if i in detailed else settings.min_faces
        before += n
        if n < max(settings.decimate_above, least):
            after += n
            continue
        va, fa = physics.mesh_vertadr[i], physics.mesh_faceadr[i]
        verts = physics.mesh_vert[va:va + physics.mesh_vertnum[i]]
        faces = physics.mesh_face[fa:fa + n]
        uv = face_uv = None
        if physics.mesh_texcoordnum[i] > 0:
            ta = physics.mesh_texcoordadr[i]
            uv = physics.mesh_texcoord[ta:ta + physics.mesh_texcoordnum[i]]
            face_uv = physics.mesh_facetexcoord[fa:fa + n]
        v, f, tex = simplify_mesh(verts, faces, uv, face_uv, max(least, int(n * settings.keep)),
                                  seams=n < settings.seams_below)
        simplified[i] = (v, f, tex)
        rot, off = _mesh_frame(physics, i)
        _set_mesh(spec.mesh(physics.mesh(i).name), v @ rot.T + off, f, tex)
        after += len(f)
    _merge_rigid_meshes(spec, physics, simplified)
    _shrink_textures(spec, physics, settings.texture_max)
    model = spec.compile()
    for what in ("nq", "nv", "nbody", "ngeom", "ncam", "nmocap"):
        if getattr(model, what) != getattr(physics, what):  # the poses are copied index by index
            raise RuntimeError(f"the cameras' copy of the scene has {what}={getattr(model, what)}, "
                               f"the scene {getattr(physics, what)}")
    return model, before, after


def _set_mesh(mesh, verts: np.ndarray, faces: np.ndarray, uv: np.ndarray | None) -> None:
    mesh.file = ""
    mesh.scale = [1.0, 1.0, 1.0]  # the compiled vertices are scaled already
    mesh.uservert = np.asarray(verts, np.float32).ravel().tolist()
    mesh.userface = np.asarray(faces, np.int32).ravel().tolist()
    mesh.usernormal = []
    mesh.userfacetexcoord = []
    mesh.usertexcoord = np.asarray(uv, np.float32).ravel().tolist() if uv is not None else []


def _shrink_textures(spec, physics: mujoco.MjModel, largest: int) -> None:
    import cv2

    for i, tex in enumerate(spec.textures):
        w, h, c = int(physics.tex_width[i]), int(physics.tex_height[i]), int(physics.tex_nchannel[i])
        if physics.tex_type[i] != mujoco.mjtTexture.mjTEXTURE_2D or max(w, h) <= largest:
            continue
        adr = physics.tex_adr[i]
        img = physics.tex_data[adr:adr + w * h * c].reshape(h, w, c)
        k = largest / max(w, h)
        small = cv2.resize(img, (max(1, round(w * k)), max(1, round(h * k))), interpolation=cv2.INTER_AREA)
        small = small.reshape(small.shape[0], small.shape[1], c)
        tex.file = ""
        tex.builtin = mujoco.mjtBuiltin.mjBUILTIN_NONE
        tex.width, tex.height, tex.nchannel = small.shape[1], small.shape[0], c
        tex.data = np.ascontiguousarray(small).tobytes()


def _appearance(m: mujoco.MjModel, g: int) -> tuple:
    """What a geom looks like: its colour and its material's (LIBERO's Panda gives each of its
    57 visual meshes a material of its own, most of them alike)."""
    mat = int(m.geom_matid[g])
    if mat < 0:
        return (tuple(np.round(m.geom_rgba[g], 4)),)
    return (tuple(np.round(m.geom_rgba[g], 4)), tuple(m.mat_texid[mat]), tuple(np.round(m.mat_rgba[mat], 4)),
            round(float(m.mat_specular[mat]), 4), round(float(m.mat_shininess[mat]), 4),
            round(float(m.mat_emission[mat]), 4), round(float(m.mat_reflectance[mat]), 4))


def _merge_rigid_meshes(spec, physics: mujoco.MjModel, simplified: dict[int, tuple]) -> None:
    """The visual mesh geoms of one body that look alike (:func:`_appearance`) drawn as one mesh.

    Software rendering pays about 50 us per geom drawn whatever its size (the Panda's links are
    57 geoms); a body's geoms move together, so one mesh in the body's frame looks the same.  The
    first geom of a group carries the merged mesh, the others are moved to a group the cameras do
    not draw, so the geoms keep their indices (segmentation and colours are looked up by them)."""
    geoms = spec.geoms
    if len(geoms) != physics.ngeom:
        return
    groups: dict[tuple, list[int]] = {}
    for g in range(physics.ngeom):
        if (physics.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or physics.geom_group[g] == COLLISION_GROUP
                or geoms[g].frame is not None):
            continue
        key = (int(physics.geom_bodyid[g]), int(physics.geom_group[g]), _appearance(physics, g))
        groups.setdefault(key, []).append(g)
    for n, members in enumerate(groups.values()):
        if len(members) < 2:
            continue
        verts, faces, uvs = [], [], []
        textured = all(physics.mesh_texcoordnum[physics.geom_dataid[g]] > 0 for g in members)
        offset = 0
        for g in members:
            i = int(physics.geom_dataid[g])
            if i in simplified:
                v, f, tex = simplified[i]
            else:
                va, fa = physics.mesh_vertadr[i], physics.mesh_faceadr[i]
                v = physics.mesh_vert[va:va + physics.mesh_vertnum[i]].astype(np.float64)
                f = physics.mesh_face[fa:fa + physics.mesh_facenum[i]].astype(np.int64)
                tex = None
                if textured:  # one texture coordinate per vertex: split the faces' corners
                    ta = physics.mesh_texcoordadr[i]
                    uv = physics.mesh_texcoord[ta:ta + physics.mesh_texcoordnum[i]]
                    ft = physics.mesh_facetexcoord[fa:fa + physics.mesh_facenum[i]]
                    v, tex, f = v[f.reshape(-1)], uv[ft.reshape(-1)], np.arange(f.size).reshape(-1, 3)
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, physics.geom_quat[g])
            verts.append(v @ rot.reshape(3, 3).T + physics.geom_pos[g])  # into the body's frame
            faces.append(f + offset)
            offset += len(v)
            if textured:
                uvs.append(tex if tex is not None else np.zeros((len(v), 2)))
        mesh = spec.add_mesh()
        mesh.name = f"vis2plan_merged_{n}"
        _set_mesh(mesh, np.vstack(verts), np.vstack(faces), np.vstack(uvs) if textured else None)
        first = geoms[members[0]]
        first.meshname = mesh.name
        first.pos = [0.0, 0.0, 0.0]
        first.quat = [1.0, 0.0, 0.0, 0.0]
        for g in members[1:]:
            geoms[g].group = HIDDEN_GROUP


def copy_pose(physics: mujoco.MjModel, pdata: mujoco.MjData, model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Put ``data`` (of the cameras' copy) in the pose of ``pdata``: bodies, cameras and lights,
    and the colours the scene set since (a stove's burner lights up)."""
    model.geom_rgba[:] = physics.geom_rgba
    model.body_pos[:] = physics.body_pos  # fixtures are placed in the model, not in qpos
    model.body_quat[:] = physics.body_quat
    data.qpos[:] = pdata.qpos
    data.mocap_pos[:] = pdata.mocap_pos
    data.mocap_quat[:] = pdata.mocap_quat
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
