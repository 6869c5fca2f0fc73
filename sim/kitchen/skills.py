"""Scripted sub-skills of the play operator.

Each sub-skill is a generator of 7-D actions.  It reads the simulator (the operator is privileged,
like a person watching the scene) and steers the commanded grip position through waypoints with a
per-skill :class:`Style` (speeds, heights, jitter), so no two executions look the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator

import numpy as np

from sim.kitchen.predicates import OBJECT_STATES

if TYPE_CHECKING:  # pragma: no cover
    from sim.kitchen.env import KitchenEnv

#: Sub-skill names; the index is the code written in ``gt/skill``.
SKILLS: tuple[str, ...] = (
    "turn_stove_on",
    "turn_stove_off",
    "bowl_to_table",
    "bowl_to_stove",
    "bowl_to_shelf",
    "pan_to_table",
    "pan_to_stove",
    "pan_to_shelf",
)

OPEN, CLOSED = 1.0, -1.0
BOWL_GRASP_Z = 0.022  # grip height above the bowl's bottom
PAN_HANDLE = np.array([0.0, -0.142, 0.026])  # grasp point on the handle, in the pan frame
PAN_SHELF_DEPTH = 0.088  # pan centre behind the shelf's front edge when stored
PAN_INSERT = 0.20  # how far in front of its stored place the pan is lowered before sliding in
#: where on the table a put-down lands, around the object's home (half-widths in x, y; m) and the
#: pan's yaw there (rad): play leaves things wherever the hand puts them, and a policy that has
#: only seen them at home cannot pick them up again once a fumble has nudged them
BOWL_TABLE_SPREAD = np.array([0.05, 0.03])
PAN_TABLE_SPREAD = np.array([0.05, 0.02])
PAN_TABLE_YAW = 0.35


def skill_effect(name: str) -> tuple[str, str]:
    """The (object, state) a sub-skill achieves."""
    table = {
        "turn_stove_on": ("stove", "on"),
        "turn_stove_off": ("stove", "off"),
        "bowl_to_table": ("bowl", "on_table"),
        "bowl_to_stove": ("bowl", "on_stove"),
        "bowl_to_shelf": ("bowl", "on_shelf"),
        "pan_to_table": ("pan", "on_table"),
        "pan_to_stove": ("pan", "on_stove"),
        "pan_to_shelf": ("pan", "in_shelf"),
    }
    return table[name]


def feasible(name: str, states: dict[str, str | None]) -> bool:
    """Whether ``name`` makes sense from the given object states (it must change something)."""
    obj, target = skill_effect(name)
    if states.get(obj) == target or states.get(obj) is None:
        return False
    if target == "on_stove":
        other = "pan" if obj == "bowl" else "bowl"
        return states.get(other) != "on_stove"
    return True


def feasible_skills(states: dict[str, str | None]) -> list[str]:
    return [s for s in SKILLS if feasible(s, states)]


@dataclass
class Style:
    """How a teleoperator happens to perform one sub-skill."""

    speed: float  # m per step when moving freely
    slow: float  # m per step near contact
    approach: float  # height above the grasp/place point where the descent starts
    travel: float  # carrying height above the table
    via: np.ndarray  # sideways offset of the path's midpoint
    noise: float  # std of the hand jitter added to each command (m)

    @classmethod
    def sample(cls, rng: np.random.Generator) -> "Style":
        return cls(
            speed=float(rng.uniform(0.018, 0.034)),
            slow=float(rng.uniform(0.007, 0.012)),
            approach=float(rng.uniform(0.05, 0.13)),
            travel=float(rng.uniform(0.21, 0.29)),
            via=rng.uniform([-0.08, -0.06, 0.0], [0.08, 0.06, 0.05]),
            noise=float(rng.uniform(0.0003, 0.0012)),
        )


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def goto(env: "KitchenEnv", rng, target, grip: float, speed: float, noise: float = 0.0,
         yaw: float = 0.0, tol: float = 0.0015, max_steps: int = 120) -> Iterator[np.ndarray]:
    """Move the commanded grip point in a straight line to ``target`` (and turn to ``yaw``)."""
    target = np.asarray(target, dtype=float)
    for _ in range(max_steps):
        delta = target - env.commanded_pos()
        dyaw = _wrap(yaw - env.commanded_yaw())
        dist = float(np.linalg.norm(delta))
        if dist <= tol and abs(dyaw) < 0.01:
            return
        step = delta if dist <= speed else delta * (speed / dist)
        if noise and dist > 4 * tol:
            step = step + rng.normal(0.0, noise, 3)
        a = np.zeros(7)
        a[:3] = step
        a[5] = np.clip(dyaw, -0.12, 0.12)
        a[6] = grip
        yield a


def hold(env: "KitchenEnv", steps: int, grip: float) -> Iterator[np.ndarray]:
    for _ in range(steps):
        a = np.zeros(7)
        a[6] = grip
        yield a


def _travel(env, rng, style: Style, start_xy, end_xy, z: float, grip: float, yaw: float = 0.0,
            yaw_end: float | None = None):
    """Carry at height ``z`` through a jittered midpoint (varied approach paths)."""
    mid = (np.asarray(start_xy) + np.asarray(end_xy)) / 2 + style.via[:2]
    yield from goto(env, rng, [mid[0], mid[1], z + style.via[2]], grip, style.speed, style.noise, yaw)
    yield from goto(env, rng, [end_xy[0], end_xy[1], z], grip, style.speed, style.noise,
                    yaw if yaw_end is None else yaw_end)


# ------------------------------------------------------------------------------------ bowl
def _bowl_target(env, rng, where: str) -> np.ndarray:
    lay = env.layout
    if where == "on_table":
        xy, z = lay.bowl_home + rng.uniform(-1, 1, 2) * BOWL_TABLE_SPREAD, 0.0
    elif where == "on_stove":
        xy, z = lay.stove_xy + rng.uniform(-0.01, 0.01, 2), lay.stove_top
    else:
        xy, z = lay.shelf_xy + rng.uniform([-0.02, -0.015], [0.02, 0.015]), lay.shelf_top
    return np.array([xy[0], xy[1], z])


def move_bowl(env: "KitchenEnv", rng, style: Style, where: str) -> Iterator[np.ndarray]:
    p = env.body_pos("bowl")
    grasp = p + [0, 0, BOWL_GRASP_Z]
    here = env.commanded_pos()
    yield from _travel(env, rng, style, here[:2], grasp[:2], max(here[2], style.travel), OPEN)
    yield from goto(env, rng, grasp + [0, 0, style.approach], OPEN, style.speed, style.noise)
    yield from goto(env, rng, grasp, OPEN, style.slow, style.noise * 0.5, tol=0.001)
    yield from hold(env, 4, CLOSED)
    yield from goto(env, rng, [grasp[0], grasp[1], style.travel], CLOSED, style.slow * 1.5)
    t = _bowl_target(env, rng, where)
    place = t + [0, 0, BOWL_GRASP_Z + 0.003]
    yield from _travel(env, rng, style, grasp[:2], place[:2], style.travel, CLOSED)
    yield from goto(env, rng, place + [0, 0, style.approach], CLOSED, style.speed, style.noise)
    yield from goto(env, rng, place, CLOSED, style.slow, style.noise * 0.5, tol=0.001)
    yield from hold(env, 3, OPEN)
    yield from goto(env, rng, place + [0, 0, style.approach + 0.04], OPEN, style.slow * 1.5)


# ------------------------------------------------------------------------------------- pan
def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _pan_yaw(env) -> float:
    from sim.kitchen.env import yaw_of

    return yaw_of(env.body_quat("pan"))


def move_pan(env: "KitchenEnv", rng, style: Style, where: str) -> Iterator[np.ndarray]:
    lay = env.layout
    yaw = _pan_yaw(env)
    center = env.body_pos("pan")
    handle = center + _yaw_rot(yaw) @ PAN_HANDLE
    in_shelf = env.object_states()["pan"] == "in_shelf"
    here = env.commanded_pos()
    yield from _travel(env, rng, style, here[:2], handle[:2], max(here[2], style.travel), OPEN,
                       yaw=0.0, yaw_end=yaw)
    yield from goto(env, rng, handle + [0, 0, style.approach], OPEN, style.speed, style.noise, yaw)
    yield from goto(env, rng, handle, OPEN, style.slow, style.noise * 0.5, yaw, tol=0.001)
    yield from hold(env, 4, CLOSED)
    if in_shelf:
        # slide the pan out of the compartment before lifting it
        out = handle + _yaw_rot(yaw) @ [0, -PAN_INSERT, 0.004]
        yield from goto(env, rng, out, CLOSED, style.slow, 0.0, yaw)
        handle = out
    yield from goto(env, rng, [handle[0], handle[1], style.travel], CLOSED, style.slow * 1.5, 0.0, yaw)

    put_yaw = 0.0  # the pan goes onto the stove and into the shelf straight
    if where == "on_table":
        c = np.array([*(lay.pan_home + rng.uniform(-1, 1, 2) * PAN_TABLE_SPREAD), 0.0])
        put_yaw = float(rng.uniform(-PAN_TABLE_YAW, PAN_TABLE_YAW))
    elif where == "on_stove":
        c = np.array([*(lay.stove_xy + rng.uniform(-0.008, 0.008, 2)), lay.stove_top])
    else:
        c = np.array([lay.shelf_xy[0] + rng.uniform(-0.008, 0.008),
                      lay.shelf_front_y + PAN_SHELF_DEPTH + rng.uniform(-0.005, 0.005), lay.shelf_floor_top])
    # slid into the shelf a little above its floor, so that a sagging pan clears the floor's edge
    place = c + _yaw_rot(put_yaw) @ PAN_HANDLE + [0, 0, 0.012 if where == "in_shelf" else 0.004]
    drop = place - [0, PAN_INSERT, 0] if where == "in_shelf" else place
    yield from _travel(env, rng, style, handle[:2], drop[:2], style.travel, CLOSED, yaw=yaw, yaw_end=put_yaw)
    yield from goto(env, rng, drop + [0, 0, style.approach], CLOSED, style.speed, style.noise, put_yaw)
    yield from goto(env, rng, drop, CLOSED, style.slow, style.noise * 0.5, put_yaw, tol=0.001)
    if where == "in_shelf":
        yield from goto(env, rng, place, CLOSED, style.slow, 0.0, tol=0.001)
    yield from hold(env, 3, OPEN)
    yield from goto(env, rng, place + [0, -0.02, style.approach + 0.04], OPEN, style.slow * 1.5, 0.0, put_yaw)


# ------------------------------------------------------------------------------------ knob
KNOB_PUSH_RADIUS = 0.03
KNOB_PUSH_Z = 0.037  # grip height at which the closed fingers meet the lever
KNOB_LEAD = 0.42  # angular offset (rad) between the pushing fingertips and the lever at first contact


def _knob_point(env, phi: float, z: float) -> np.ndarray:
    k = env.layout.knob_xy
    return np.array([k[0] + KNOB_PUSH_RADIUS * np.sin(phi), k[1] - KNOB_PUSH_RADIUS * np.cos(phi), z])


def _knob_start_phi(env, on: bool) -> float:
    """Where a push starts on the arc: clear of the lever, on the side it is pushed from."""
    return env.knob_angle() - (1.0 if on else -1.0) * (KNOB_LEAD + 0.35)


def turn_knob(env: "KitchenEnv", rng, style: Style, on: bool) -> Iterator[np.ndarray]:
    """Push the lever round its hinge with closed fingers, watching the knob until it is there."""
    theta = env.knob_angle()
    sign = 1.0 if on else -1.0
    goal = rng.uniform(1.3, 1.5) if on else rng.uniform(0.02, 0.15)
    phi = _knob_start_phi(env, on)
    start = _knob_point(env, phi, KNOB_PUSH_Z)
    here = env.commanded_pos()
    # the fingertips turn with the arc (yaw = phi) so that their thin side meets the lever
    yield from _travel(env, rng, style, here[:2], start[:2], max(here[2], style.travel), CLOSED,
                       yaw=0.0, yaw_end=phi)
    yield from goto(env, rng, start + [0, 0, style.approach], CLOSED, style.speed, style.noise, phi)
    yield from goto(env, rng, start, CLOSED, style.slow, 0.0, phi, tol=0.001)
    step = 0.09 * sign  # rad of arc per waypoint
    for _ in range(60):
        theta = env.knob_angle()
        if (on and theta >= goal) or (not on and theta <= goal):
            break
        # keep the fingers just behind the lever so that it turns with them
        phi = min(phi + step, theta - KNOB_LEAD + 0.15) if on else max(phi + step, theta + KNOB_LEAD - 0.15)
        yield from goto(env, rng, _knob_point(env, phi, KNOB_PUSH_Z), CLOSED, style.slow, 0.0, phi,
                        tol=0.002, max_steps=3)
    # back away along the arc a little, then up, turning back straight
    phi -= sign * 0.3
    back = _knob_point(env, phi, KNOB_PUSH_Z)
    yield from goto(env, rng, back, CLOSED, style.slow, 0.0, phi)
    yield from goto(env, rng, back + [0, 0, style.approach + 0.05], CLOSED, style.slow * 1.5, 0.0, 0.0)


def run_skill(name: str, env: "KitchenEnv", rng: np.random.Generator, style: Style | None = None):
    """Generator of the actions of sub-skill ``name`` from the current scene."""
    if name not in SKILLS:
        raise ValueError(f"unknown sub-skill {name!r}; known: {', '.join(SKILLS)}")
    style = style or Style.sample(rng)
    obj, target = skill_effect(name)
    if obj == "stove":
        return turn_knob(env, rng, style, on=target == "on")
    if obj == "bowl":
        return move_bowl(env, rng, style, target)
    assert target in OBJECT_STATES["pan"]
    return move_pan(env, rng, style, target)


# --------------------------------------------------------------------------------- fumbles
#: how far above the grasp (or push) point a fumbled try stops: clear of the rim, handle or lever
FUMBLE_CLEARANCE = {"bowl": (0.05, 0.07), "pan": (0.03, 0.05), "stove": (0.03, 0.05)}
#: how far to the side of it (m)
FUMBLE_MISS = {"bowl": (0.04, 0.06), "pan": (0.035, 0.05), "stove": (0.0, 0.0)}


def fumble(name: str, env: "KitchenEnv", rng: np.random.Generator, style: Style | None = None) -> Iterator[np.ndarray]:
    """A failed try at sub-skill ``name`` that leaves every object state as it was.

    The hand comes down beside the grasp point, a few centimetres off in a random direction and
    above the rim or handle (for the knob: just above the lever), shuts the fingers on nothing,
    lifts away, lingers and (for a grasp) opens again. Real play data is full of such slips and
    their repair: a policy trained on it has seen what a missed grasp looks like and what comes
    next (the sub-skill, tried again). The miss is off to a random side, so that a policy
    imitating the approach still averages to the right point rather than learning to stop short.
    """
    if name not in SKILLS:
        raise ValueError(f"unknown sub-skill {name!r}; known: {', '.join(SKILLS)}")
    style = style or Style.sample(rng)
    obj, target = skill_effect(name)
    if obj == "stove":  # the fingers are closed for a push all along
        phi = _knob_start_phi(env, target == "on")
        point, yaw, grip = _knob_point(env, phi, KNOB_PUSH_Z), phi, CLOSED
    elif obj == "bowl":
        point, yaw, grip = env.body_pos("bowl") + [0, 0, BOWL_GRASP_Z], 0.0, OPEN
    else:
        yaw = _pan_yaw(env)
        point, grip = env.body_pos("pan") + _yaw_rot(yaw) @ PAN_HANDLE, OPEN
    lo, hi = FUMBLE_CLEARANCE[obj]
    ang = rng.uniform(-np.pi, np.pi)
    point = point + rng.uniform(*FUMBLE_MISS[obj]) * np.array([np.cos(ang), np.sin(ang), 0.0])
    here = env.commanded_pos()
    yield from _travel(env, rng, style, here[:2], point[:2], max(here[2], style.travel), grip,
                       yaw=0.0, yaw_end=yaw)
    yield from goto(env, rng, point + [0, 0, style.approach + hi], grip, style.speed, style.noise, yaw)
    early = point + [0, 0, rng.uniform(lo, hi)]
    yield from goto(env, rng, early, grip, style.slow, style.noise * 0.5, yaw, tol=0.001)
    yield from hold(env, 4, CLOSED)
    yield from goto(env, rng, early + [0, 0, rng.uniform(0.04, 0.10)], CLOSED, style.slow * 1.5, 0.0, yaw)
    yield from hold(env, int(rng.integers(2, 12)), CLOSED)
    if grip == OPEN:
        yield from hold(env, 3, OPEN)
