"""Contact sheets: a grid of frames of one episode so that a person can look at the data."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from sim.files import replacing
from sim.playdata import PlayData, PlayDataError


def _label(tile: np.ndarray, text: str) -> np.ndarray:
    bar = np.full((18, tile.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, text, (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (20, 20, 20), 1, cv2.LINE_AA)
    return np.concatenate([tile, bar], 0)


def contact_sheet(frames: list[np.ndarray], labels: list[str], cols: int = 6, scale: int = 2) -> np.ndarray:
    """RGB grid of ``frames`` (each upscaled ``scale`` x, pixel-exact) with a caption under each."""
    tiles = []
    for img, text in zip(frames, labels):
        big = cv2.resize(img, (img.shape[1] * scale, img.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
        tiles.append(_label(big, text))
    blank = np.full_like(tiles[0], 255)
    while len(tiles) % cols:
        tiles.append(blank)
    rows = [np.concatenate(tiles[i:i + cols], 1) for i in range(0, len(tiles), cols)]
    return np.concatenate(rows, 0)


def write_png(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write an RGB image atomically (temp file + rename)."""
    path = Path(path)
    if path.parent and not path.parent.is_dir():
        raise PlayDataError(f"cannot write {path}: directory {path.parent} does not exist")
    with replacing(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
            raise PlayDataError(f"cannot write {path}")
    return path


def episode_preview(play: PlayData, episode: str, out: str | os.PathLike, n: int = 24) -> Path:
    """Contact sheet of ``n`` evenly spaced frames of ``episode``, captioned with the running sub-skill."""
    T = play.num_samples(episode)
    ts = np.unique(np.linspace(0, T - 1, n).round().astype(int))
    images = play.images(episode)
    try:
        gt = play.ground_truth(episode)
        names = ["idle" if gt.skill[t] < 0 else gt.skills[gt.skill[t]] for t in ts]
    except PlayDataError:
        names = [""] * len(ts)
    labels = [f"{episode} t={t} {s}" for t, s in zip(ts, names)]
    return write_png(out, contact_sheet([images[t] for t in ts], labels))
