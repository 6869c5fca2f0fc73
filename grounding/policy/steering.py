"""Position chunks as actions: the hand steered toward each predicted position in turn (light: no
torch, so that benchmarks replaying recorded motion steer exactly as the policy does)."""

from __future__ import annotations

import numpy as np


def chunk_start(hand: np.ndarray, last_target: np.ndarray | None, carry_m: float) -> np.ndarray:
    """Where a position chunk's relative targets are measured from: the hand, or (``carry_m`` > 0)
    the last chunk's last target, at most ``carry_m`` metres from the hand.

    A steered hand lags its target while it moves (about a step's motion over the gain); measuring
    from the hand drops that lag at every chunk, so each chunk falls short of the motion it
    predicts. The limit keeps a blocked hand from winding its target up."""
    start = np.asarray(hand, np.float64).copy()
    if carry_m > 0 and last_target is not None:
        lag = np.asarray(last_target, np.float64) - start
        n = float(np.linalg.norm(lag))
        start += lag if n <= carry_m else lag * (carry_m / n)
    return start


def steer(target: np.ndarray, hand: np.ndarray, gain: float, high: np.ndarray) -> np.ndarray:
    """The translation command (3,) that moves the hand toward ``target``, within the action bounds."""
    high = np.asarray(high)[:3]
    return np.clip((np.asarray(target) - np.asarray(hand)) * gain, -high, high)
