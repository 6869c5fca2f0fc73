"""Stable states: peaks of the temporal similarity S_t are the keyframes of an episode.

S_t = sum over objects of cos(f_t, f_t+1) (the paper), plus an optional term for the robot's own
stillness, ``robot_weight * exp(-|eef_t+1 - eef_t| / robot_speed)``: with objects alone, the
stretch after a placement, the pause and the next approach look equally still, and the chosen
peak may land in the approach; the robot term puts it in the pause, and a peak where the robot
term is below ``robot_still`` (the hand creeping up on an object past a still scene) is no stable
state at all.  Nor is a hand that holds something: fingers stopped part-way (between the dataset's
fully closed and fully open widths, see :func:`hold_band`) grip an object, so the robot term is
zero there (a put-down pressed onto the table, the pause before the fingers open: the hand rests,
the object is not at rest in its own state).  S_t is smoothed with a
Gaussian and its peaks are found by non-maximum suppression within a window, keeping peaks that
stand out (prominence) and last (width).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, grey_opening
from scipy.signal import find_peaks

from symbolize.config import SymbolizeConfig
from symbolize.normalize import cosine_consecutive


@dataclass
class Curves:
    """Similarity curves of one episode; index t compares frames t and t+1."""

    objects: dict[str, np.ndarray]  # per-object cos(f_t, f_t+1), (T-1,)
    robot: np.ndarray | None  # robot stillness term, (T-1,)
    total: np.ndarray  # S_t, (T-1,)
    smooth: np.ndarray  # Gaussian-smoothed S_t, (T-1,)
    keyframes: np.ndarray  # chosen frame indices, ascending


def robot_motion(proprio: dict[str, np.ndarray], rot_scale: float = 0.05) -> np.ndarray | None:
    """How much the robot moves between consecutive frames, in meters: end-effector translation,
    plus ``rot_scale`` m per radian of rotation, plus the change of the finger opening."""
    parts = []
    if "eef_pos" in proprio:
        parts.append(np.linalg.norm(np.diff(np.asarray(proprio["eef_pos"], np.float64), axis=0), axis=1))
    if "eef_quat" in proprio:
        q = np.asarray(proprio["eef_quat"], np.float64)
        q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
        dot = np.clip(np.abs((q[1:] * q[:-1]).sum(1)), 0.0, 1.0)
        parts.append(rot_scale * 2.0 * np.arccos(dot))
    if "gripper_qpos" in proprio:
        parts.append(np.abs(np.diff(np.asarray(proprio["gripper_qpos"], np.float64), axis=0)).sum(1))
    return np.sum(parts, axis=0) if parts else None


def robot_term(motion: np.ndarray, speed: float, min_still: int) -> np.ndarray:
    """exp(-motion / speed), opened (min then max filter) over ``min_still`` frames so that the
    brief stops inside a skill do not count as stillness."""
    r = np.exp(-np.asarray(motion, np.float64) / speed)
    return grey_opening(r, size=max(1, min_still), mode="nearest") if min_still > 1 else r


def finger_width(gripper_qpos: np.ndarray) -> np.ndarray:
    """How far the fingers are apart (the sum of the finger joints' magnitudes), per frame."""
    return np.abs(np.asarray(gripper_qpos, np.float64)).sum(1)


def hold_band(widths: np.ndarray, low: float, high: float) -> tuple[float, float] | None:
    """The finger widths at which the hand holds something: above the fully closed width (the
    dataset's 1st percentile) by ``low`` of the range and below the fully open one (its 99th) by
    ``1 - high``; None where the fingers barely move in the whole dataset."""
    w = np.asarray(widths, np.float64)
    if not len(w):
        return None
    closed, opened = np.percentile(w, [1, 99])
    span = opened - closed
    if span <= 1e-6:
        return None
    return float(closed + low * span), float(closed + high * span)


def holding(gripper_qpos: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """Frames whose fingers are stopped part-way, on something (see :func:`hold_band`)."""
    w = finger_width(gripper_qpos)
    return (w > band[0]) & (w < band[1])


def find_keyframes(smooth: np.ndarray, cfg: SymbolizeConfig) -> np.ndarray:
    """Peaks of the smoothed S_t.  The signal is padded with its minimum so that a stable state
    at the very start or end of an episode is found too."""
    low = float(smooth.min())
    padded = np.concatenate([[low], smooth, [low]])
    peaks, _ = find_peaks(padded, distance=max(1, cfg.nms_window), prominence=cfg.min_prominence,
                          width=cfg.min_width)
    return (peaks - 1).astype(np.int64)


def similarity_curves(features: dict[str, np.ndarray], proprio: dict[str, np.ndarray] | None,
                      cfg: SymbolizeConfig, hold: tuple[float, float] | None = None) -> Curves:
    """Curves and keyframes of one episode from normalized per-object features (T, D) and the
    robot's proprioception (see :func:`robot_motion`; ``None`` or empty for objects only).
    ``hold`` is the dataset's :func:`hold_band`: the robot term is zero wherever the hand holds
    something (None: never)."""
    per_obj = {o: cosine_consecutive(f) for o, f in features.items()}
    total = np.sum(list(per_obj.values()), axis=0)
    robot = None
    motion = robot_motion(proprio) if proprio and cfg.robot_weight > 0 else None
    if motion is not None:
        robot = robot_term(motion, cfg.robot_speed, cfg.robot_min_still)
        if hold is not None and "gripper_qpos" in proprio:
            held = holding(proprio["gripper_qpos"], hold)
            robot = robot * ~(held[1:] | held[:-1])
        total = total + cfg.robot_weight * robot
    smooth = gaussian_filter1d(total, cfg.sigma, mode="nearest")
    keyframes = find_keyframes(smooth, cfg)
    if robot is not None and cfg.robot_still > 0:
        # a scene that stands still while the hand creeps up on an object is not a stable state
        keyframes = keyframes[robot[keyframes] >= cfg.robot_still]
    return Curves(per_obj, robot, total, smooth, keyframes)
