"""Scripted sub-skills in LIBERO's KITCHEN_SCENE9, for the Panda under OSC_POSE control.

The same sub-skills as the kitchen (``sim.kitchen.skills.SKILLS``, same names and effects).  Each
is a generator of 7-D OSC_POSE actions that reads the simulator like a person watching the scene
(object poses, the knob's angle: the operator is privileged) and steers the gripper through
waypoints with a per-execution :class:`Style`, so no two executions look the same:

* the stove: the fingers close on the knob's bar over its hinge and the wrist twists it (LIBERO's
  ``Turnon`` holds from 0.5 rad; on is turned to about 1.1, off back to about 0.1);
* the bowl: held by its rim (2.2 cm off its centre: a centred grasp wedges), carried above the
  shelf's top when it goes there;
* the pan: held by its handle, the wrist turned across it; into the shelf's upper compartment it
  goes in front of the opening at the middle board's height and slides in.

OSC tracks a command with a lag (about 1 cm per step at full action), so waypoints are reached by
a proportional command with a tolerance rather than by fixed steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator

import numpy as np

from sim.kitchen.skills import SKILLS, feasible, feasible_skills, skill_effect  # noqa: F401  (one list)
from sim.libero import scene

if TYPE_CHECKING:  # pragma: no cover
    from sim.libero.world import LiberoWorld

OPEN, CLOSED = -1.0, 1.0  # robosuite's gripper command
OSC_STEP = 0.05  # metres per step at action 1.0 (OSC_POSE's output_max)
YAW_STEP = 0.5  # radians per step at action 1.0
BOWL_RIM = np.array([0.0, 0.022, 0.02])  # grasp point from the bowl's origin (world frame)
KNOB_ON, KNOB_OFF = 1.1, 0.1  # knob angles the stove skills turn to (Turnon from 0.5)
KNOB_GRASP_Z = 0.035  # above the knob's hinge: the fingers close on its bar
PAN_HANDLE_GEOM = "chefmate_8_frypan_1_g1"  # the handle's collision box
PAN_GRASP_UP = 0.002  # grasp height above the handle box's centre
#: how far from the robot's base (horizontally) the arm still points the hand straight down over
#: the pan's handle; a handle beyond it (on the stove, pointing away) is held nearer the pan
PAN_REACH = 0.72
PAN_GRASP_SHIFT = 0.05  # at most this far from the handle's middle (the box is 13 cm long)
#: put-down spots: table spots around the objects' init regions (half-widths, m)
BOWL_TABLE = (np.array([-0.15, 0.10]), np.array([0.04, 0.03]))
PAN_TABLE = (np.array([0.05, 0.0]), np.array([0.03, 0.03]))
SHELF_BOARD_Z = 0.991  # the shelf's middle board (the upper compartment's floor)
BOWL_SPEED = 0.5  # the fastest carry of the bowl, as a share of OSC's full step


@dataclass
class Style:
    """How a teleoperator happens to perform one sub-skill."""

    gain: float  # metres of error that command a full-speed step (smaller: brisker)
    approach: float  # height above a grasp/place point where the descent starts
    carry: float  # lift above the table while carrying
    place: np.ndarray  # offset of a put-down from the spot's centre (x, y)
    noise: float  # std of the hand's jitter on each command (action units)

    @classmethod
    def sample(cls, rng: np.random.Generator) -> "Style":
        return cls(gain=float(rng.uniform(0.015, 0.03)), approach=float(rng.uniform(0.07, 0.12)),
                   carry=float(rng.uniform(0.12, 0.18)), place=rng.uniform(-1, 1, 2),
                   noise=float(rng.uniform(0.0, 0.05)))


def upright_turn(world: "LiberoWorld", yaw: float | None = None) -> np.ndarray:
    """The rotation (axis x angle, world frame) from the gripper's orientation now to pointing
    straight down, heading ``yaw`` (None: its heading now).  OSC_POSE is only ever given deltas,
    so the hand's tilt drifts under loads (a twisted knob, a pan held by its handle) unless it is
    steered back: a hand tilted by 10-40 degrees lets a pan pivot out of level in the fingers."""
    from scipy.spatial.transform import Rotation

    heading = world.eef_yaw() if yaw is None else yaw
    c, s = np.cos(heading), np.sin(heading)
    want = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # columns: x, y, z (down)
    return Rotation.from_matrix(want @ world.eef_rot().T).as_rotvec()


def level_turn(up: np.ndarray) -> np.ndarray:
    """The rotation (axis x angle, world frame) that turns a load's up axis ``up`` to vertical."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    axis = np.cross(up, [0.0, 0.0, 1.0])
    s = float(np.linalg.norm(axis))
    return axis / s * np.arctan2(s, up[2]) if s > 1e-9 else np.zeros(3)


def goto(world: "LiberoWorld", rng, target, grip: float, style: Style, yaw: float | None = None,
         tol: float = 0.005, max_steps: int = 90, gain: float | None = None,
         level: Callable[[], np.ndarray] | None = None, speed: float = 1.0) -> Iterator[np.ndarray]:
    """Proportional OSC commands to ``target`` (the hand kept pointing down, the wrist turned to
    ``yaw``) until within ``tol``, at most ``speed`` x :data:`OSC_STEP` per step and axis.  With
    ``level`` (the held load's up axis, read each step) the hand tilts to keep the load level
    instead of pointing straight down."""
    target = np.asarray(target, float)
    g = style.gain if gain is None else gain
    for _ in range(max_steps):
        delta = target - world.eef_pos()
        turn = upright_turn(world, yaw)
        if level is not None:  # the load level, the heading kept
            turn = level_turn(level()) + [0.0, 0.0, turn[2]]
        if np.linalg.norm(delta) < tol and np.linalg.norm(turn) < 0.05:
            return
        a = np.zeros(7)
        a[:3] = np.clip(delta / g + rng.normal(0.0, style.noise, 3), -speed, speed)
        a[3:6] = np.clip(turn / (2 * YAW_STEP), -1.0, 1.0)
        a[6] = grip
        yield a


def hold(steps: int, grip: float) -> Iterator[np.ndarray]:
    for _ in range(steps):
        yield np.r_[np.zeros(6), grip]


def _lift(world, rng, style, grip, up: float, yaw=None) -> Iterator[np.ndarray]:
    p = world.eef_pos()
    yield from goto(world, rng, p + [0, 0, up], grip, style, yaw, tol=0.01, max_steps=40)


# ---------------------------------------------------------------------------------- stove
def turn_stove(world: "LiberoWorld", rng, style: Style, on: bool) -> Iterator[np.ndarray]:
    axis, angle = world.knob_axis(), world.knob_angle()
    yaw = world.home_yaw + angle  # the fingers across the bar wherever it points now
    grasp = axis + [0, 0, KNOB_GRASP_Z]
    yield from goto(world, rng, grasp + [0, 0, style.approach], OPEN, style, yaw)
    yield from goto(world, rng, grasp, OPEN, style, yaw, tol=0.003, max_steps=50)
    yield from hold(8, CLOSED)
    goal, sign = (KNOB_ON, 1.0) if on else (KNOB_OFF, -1.0)
    for _ in range(60):
        if sign * (world.knob_angle() - goal) >= 0:
            break
        a = np.zeros(7)
        a[:3] = np.clip((grasp - world.eef_pos()) / 0.02, -1, 1)
        a[5], a[6] = 0.3 * sign, CLOSED
        yield a
    yield from hold(5, OPEN)
    yield from _lift(world, rng, style, OPEN, style.approach)


# ----------------------------------------------------------------------------------- bowl
def _bowl_spot(world: "LiberoWorld", style: Style, where: str) -> np.ndarray:
    if where == "on_table":
        c, half = BOWL_TABLE
        xy = c + style.place * half
        return np.r_[xy, world.table_top() + 0.024]
    if where == "on_stove":
        return world.site_pos("flat_stove_1_cook_region") + np.r_[style.place * 0.01, 0.03]
    return world.site_pos("wooden_two_layer_shelf_1_top_side") + np.r_[style.place * [0.03, 0.02], 0.03]


def _bowl_rim(world: "LiberoWorld") -> np.ndarray:
    """The grasp point from the bowl's origin: :data:`BOWL_RIM`, or the rim's opposite side where
    the pan's handle lies nearer to it (a pan on the stove can point its handle at the bowl, and
    the fingers closing on that side caught the handle)."""
    near, far = BOWL_RIM, BOWL_RIM * [1.0, -1.0, 1.0]
    handle, bowl = world.pan_handle(), world.body_pos("bowl")
    return near if np.linalg.norm(bowl + near - handle) >= np.linalg.norm(bowl + far - handle) else far


def move_bowl(world: "LiberoWorld", rng, style: Style, where: str) -> Iterator[np.ndarray]:
    rim = _bowl_rim(world)
    grasp = world.body_pos("bowl") + rim
    yaw = world.home_yaw
    yield from goto(world, rng, grasp + [0, 0, style.approach], OPEN, style, yaw)
    yield from goto(world, rng, grasp, OPEN, style, yaw, tol=0.003, max_steps=60)
    yield from hold(10, CLOSED)
    spot = _bowl_spot(world, style, where) + rim - [0, 0, rim[2]]
    high = max(grasp[2], spot[2]) + style.carry
    # held by the rim, the bowl slipped out of the fingers on a full-speed carry (1 m/s) high
    # above the table on its way to the shelf: it is carried at most at half that
    yield from goto(world, rng, np.r_[grasp[:2], high], CLOSED, style, yaw, tol=0.01, speed=BOWL_SPEED)
    yield from goto(world, rng, np.r_[spot[:2], high], CLOSED, style, yaw, tol=0.01, speed=BOWL_SPEED)
    yield from goto(world, rng, spot, CLOSED, style, yaw, tol=0.004, max_steps=60, speed=BOWL_SPEED)
    yield from hold(8, OPEN)
    yield from _lift(world, rng, style, OPEN, style.approach)


# ------------------------------------------------------------------------------------ pan
def _pan_spot(world: "LiberoWorld", style: Style, where: str) -> np.ndarray:
    """Where the pan's origin goes."""
    if where == "on_table":
        c, half = PAN_TABLE
        return np.r_[c + style.place * half, world.table_top() + 0.024]
    if where == "on_stove":
        return world.site_pos("flat_stove_1_cook_region") + np.r_[style.place * 0.01, 0.0]
    region = world.site_pos("wooden_two_layer_shelf_1_top_region")
    return np.r_[region[:2] + style.place * [0.02, 0.01], SHELF_BOARD_Z + 0.006]


def _pan_grasp(world: "LiberoWorld") -> np.ndarray:
    """Where on the handle the fingers close: its middle, or up to :data:`PAN_GRASP_SHIFT` nearer
    the pan where the middle lies beyond :data:`PAN_REACH`.  A stretched arm could not point the
    hand down there (it stayed tilted by 15-20 degrees, 1.5-3 cm off): the pan then slipped or
    pivoted out of level, or stuck in the opened fingers."""
    handle = world.pan_handle()
    beyond = np.linalg.norm(handle[:2] - world.robot_base()[:2]) - PAN_REACH
    return handle + world.pan_handle_inward() * float(np.clip(beyond, 0.0, PAN_GRASP_SHIFT))


def _place_turn(world: "LiberoWorld", spot: np.ndarray, out: np.ndarray) -> float:
    """How far (radians about the vertical, the smallest of 0, +-5, ... +-90 degrees) the held pan
    turns on its way so that the hand is within :data:`PAN_REACH` of the robot's base at the
    put-down.  A pan picked with its handle pointing away and put on the stove as it was held left
    the hand 0.8 m out: the elbow straight against its limit, where OSC could no longer pull the
    arm back (the goal photo's scene, and every later skill, stuck there)."""
    base = world.robot_base()[:2]
    best, best_reach = 0.0, np.inf
    for mag in np.radians(np.arange(0, 91, 5)):
        for th in (mag, -mag):
            c, s = np.cos(th), np.sin(th)
            reach = np.linalg.norm(spot[:2] + [c * out[0] - s * out[1], s * out[0] + c * out[1]] - base)
            if reach <= PAN_REACH:
                return float(th)
            if reach < best_reach:
                best, best_reach = float(th), reach
    return best


def _shelf_turn(out: np.ndarray) -> float:
    """The turn (radians about the vertical, at most 90 degrees either way) that points the held
    pan's handle ``out`` along +y, as in the scene's init states: the slide into the shelf's upper
    compartment was made for that heading."""
    err = np.pi / 2 - np.arctan2(out[1], out[0])
    return float(np.clip((err + np.pi) % (2 * np.pi) - np.pi, -np.pi / 2, np.pi / 2))


def move_pan(world: "LiberoWorld", rng, style: Style, where: str) -> Iterator[np.ndarray]:
    origin, handle = world.body_pos("pan"), _pan_grasp(world)
    out = handle - origin  # the handle from the pan's origin, kept while carrying
    yaw = world.home_yaw + np.arctan2(out[1], out[0])  # the fingers across the handle
    in_shelf = world.object_states()["pan"] == "in_shelf"
    grasp = handle + [0, 0, PAN_GRASP_UP]
    yield from goto(world, rng, grasp + [0, 0, style.approach], OPEN, style, yaw, max_steps=120)
    yield from goto(world, rng, grasp, OPEN, style, yaw, tol=0.003, max_steps=60)
    yield from hold(10, CLOSED)
    # the pan hangs from its handle and pivots in the fingers as it is carried (10-15 degrees
    # after a brisk carry, enough for its far rim to catch on the shelf's board): the hand keeps it level
    level = lambda: world.body_up("pan")  # noqa: E731

    def carry(target, turn=0.0, **kw):  # a move with the pan held, and levelled
        return goto(world, rng, target, CLOSED, style, yaw + turn, level=level, **kw)

    if in_shelf:  # slide it out of the compartment first, at the board's height
        front = grasp + np.r_[out[:2] / np.linalg.norm(out[:2]) * 0.2, 0.01]
        yield from carry(front, tol=0.006)
        grasp = front
    spot = _pan_spot(world, style, where)
    # into the shelf the pan slides handle first out of the opening, the handle pointing +y as the
    # init states hold it (a pan turned by an earlier put-down is turned back); elsewhere it turns
    # only as far as the reach asks
    turn = _shelf_turn(out) if where == "in_shelf" else _place_turn(world, spot, out)
    c, si = np.cos(turn), np.sin(turn)
    out = np.array([c * out[0] - si * out[1], si * out[0] + c * out[1], out[2]])
    hold_at = spot + out + [0, 0, PAN_GRASP_UP]
    high = max(grasp[2], hold_at[2]) + style.carry
    yield from carry(np.r_[grasp[:2], high], tol=0.01)
    if where == "in_shelf":  # in front of the opening, at the board's height, then in
        front = hold_at + np.r_[out[:2] / np.linalg.norm(out[:2]) * 0.2, 0.012]
        yield from carry(np.r_[front[:2], high], turn, tol=0.01)
        yield from carry(front, turn, tol=0.006)
        yield from carry(hold_at + [0, 0, 0.012], turn, tol=0.005, gain=0.04)
    else:
        yield from carry(np.r_[hold_at[:2], high], turn, tol=0.01)
    yield from carry(hold_at, turn, tol=0.004, max_steps=60)
    yield from hold(8, OPEN)
    if where == "in_shelf":  # back out of the opening before going up
        yield from goto(world, rng, world.eef_pos() + np.r_[out[:2] / np.linalg.norm(out[:2]) * 0.06, 0.0],
                        OPEN, style, tol=0.01, max_steps=30)
    yield from _lift(world, rng, style, OPEN, style.approach)


def run_skill(name: str, world: "LiberoWorld", rng: np.random.Generator) -> Iterator[np.ndarray]:
    """The actions of sub-skill ``name`` from the current scene, in a freshly sampled style."""
    style = Style.sample(rng)
    obj, target = skill_effect(name)
    if obj == "stove":
        yield from turn_stove(world, rng, style, target == "on")
    elif obj == "bowl":
        yield from move_bowl(world, rng, style, target)
    else:
        yield from move_pan(world, rng, style, target)


__all__ = ["SKILLS", "Style", "feasible", "feasible_skills", "run_skill", "skill_effect", "scene"]
