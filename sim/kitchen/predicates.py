"""The kitchen's own predicates: what the simulator says is true, used for ground truth and success.

Everything is read from the MuJoCo state (body poses, joint angles, contacts), never from learned
symbols.  Support predicates ask for the object to be upright and resting at the height of its
support, inside the support's footprint, and not held by the gripper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from sim.kitchen.env import KitchenEnv

#: Object-state names per task object, in the order of the integer codes of ``gt/object_states``.
OBJECT_STATES: dict[str, tuple[str, ...]] = {
    "bowl": ("on_table", "on_stove", "on_shelf"),
    "pan": ("on_table", "on_stove", "in_shelf"),
    "stove": ("off", "on"),
}
KNOB_ON_ANGLE = 0.8  # rad; the knob turns from 0 (off) to 1.6
_HEIGHT_TOL = 0.012
_UPRIGHT = 0.94  # cos of the largest tilt still counted as resting upright


@dataclass(frozen=True)
class Layout:
    """Where the fixed furniture is, read from the model so that the XML stays the one source."""

    stove_xy: np.ndarray
    stove_half: np.ndarray
    stove_top: float
    shelf_xy: np.ndarray
    shelf_half: np.ndarray  # outer half extents (x, y)
    shelf_inner_half_x: float
    shelf_floor_top: float
    shelf_top: float
    knob_xy: np.ndarray
    pan_home: np.ndarray
    bowl_home: np.ndarray

    @classmethod
    def from_model(cls, m) -> "Layout":
        def geom_size(name):
            return m.geom(name).size.copy()

        stove = m.body("stove").pos[:2].copy()
        base = geom_size("stove_base")
        shelf = m.body("shelf").pos[:2].copy()
        floor = geom_size("shelf_floor")
        top = geom_size("shelf_top")
        side = geom_size("shelf_left")
        inner_x = abs(m.geom("shelf_left").pos[0]) - side[0]
        return cls(
            stove_xy=stove,
            stove_half=base[:2].copy(),
            stove_top=float(m.geom("stove_base").pos[2] + base[2]),
            shelf_xy=shelf,
            shelf_half=top[:2].copy(),
            shelf_inner_half_x=float(inner_x),
            shelf_floor_top=float(m.geom("shelf_floor").pos[2] + floor[2]),
            shelf_top=float(m.geom("shelf_top").pos[2] + top[2]),
            knob_xy=stove + m.body("knob").pos[:2],
            pan_home=m.body("pan").pos[:2].copy(),
            bowl_home=m.body("bowl").pos[:2].copy(),
        )

    @property
    def shelf_front_y(self) -> float:
        return float(self.shelf_xy[1] - self.shelf_half[1])


def _inside(xy, center, half, margin=0.0) -> bool:
    return bool(np.all(np.abs(np.asarray(xy) - center) <= np.asarray(half) - margin))


def _pose(env: "KitchenEnv", name: str):
    d = env.data.body(name)
    pos = d.xpos
    # z axis of the body in world coordinates = third column of the rotation matrix
    up = d.xmat.reshape(3, 3)[2, 2]
    return pos, up


def grasped(env: "KitchenEnv") -> str | None:
    """The object held between both fingers, if any (by contacts with both jaws)."""
    m, d = env.model, env.data
    touching: dict[str, set[int]] = {}
    left, right = m.body("finger_left").id, m.body("finger_right").id
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        for fb, ob in ((b1, b2), (b2, b1)):
            if fb in (left, right):
                name = m.body(ob).name
                if name in ("bowl", "pan"):
                    touching.setdefault(name, set()).add(fb)
    for name, fingers in touching.items():
        if len(fingers) == 2:
            return name
    return None


def stove_on(env: "KitchenEnv") -> bool:
    return env.knob_angle() > KNOB_ON_ANGLE


def _support(env: "KitchenEnv", name: str, held: str | None) -> str | None:
    if held == name:
        return None
    lay = env.layout
    pos, up = _pose(env, name)
    if up < _UPRIGHT:
        return None
    z = pos[2]
    xy = pos[:2]
    if abs(z - lay.stove_top) < _HEIGHT_TOL and _inside(xy, lay.stove_xy, lay.stove_half):
        return "on_stove"
    if name == "bowl" and abs(z - lay.shelf_top) < _HEIGHT_TOL and _inside(xy, lay.shelf_xy, lay.shelf_half):
        return "on_shelf"
    if name == "pan" and abs(z - lay.shelf_floor_top) < _HEIGHT_TOL and _inside(
        xy, lay.shelf_xy, (lay.shelf_inner_half_x, lay.shelf_half[1])
    ):
        return "in_shelf"
    if abs(z) < _HEIGHT_TOL and not _inside(xy, lay.shelf_xy, lay.shelf_half, margin=-0.02):
        return "on_table"
    return None


def object_states(env: "KitchenEnv") -> dict[str, str | None]:
    """``{"bowl": "on_table"|..., "pan": ..., "stove": "off"|"on"}``; ``None`` where nothing supports it."""
    held = grasped(env)
    return {
        "bowl": _support(env, "bowl", held),
        "pan": _support(env, "pan", held),
        "stove": "on" if stove_on(env) else "off",
    }


def all_predicates(env: "KitchenEnv") -> dict[str, bool]:
    states = object_states(env)
    held = grasped(env)
    out = {"stove_on": states["stove"] == "on"}
    for obj in ("bowl", "pan"):
        for s in OBJECT_STATES[obj]:
            out[f"{obj}_{s}"] = states[obj] == s
        out[f"{obj}_grasped"] = held == obj
    return out


def off_table(env: "KitchenEnv") -> str | None:
    """Name of a movable object that fell off the table or tipped over, if any."""
    for name in ("bowl", "pan"):
        pos, up = _pose(env, name)
        if pos[2] < -0.05 or abs(pos[0]) > 0.58 or pos[1] < -0.38 or pos[1] > 0.5:
            return name
        if up < 0.5 and grasped(env) != name:
            return name
    return None
