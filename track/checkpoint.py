"""Local ``transformers`` checkpoints for the model-based tracking methods (``owlv2``, ``sam2``):
the path checked, transformers imported quietly, the model loaded, each failure a one-line error.
Nothing is downloaded."""

from __future__ import annotations

from pathlib import Path
from typing import Callable


def track_error(message: str):
    from track.run import TrackError

    return TrackError(message)


def checkpoint_dir(arg: str | None, method: str, holds: str) -> Path:
    """The checkpoint directory ``--method METHOD:PATH`` names (``holds``: what it should hold)."""
    if not arg:
        raise track_error(f"{method} needs a local checkpoint: --method {method}:PATH (nothing is downloaded)")
    path = Path(arg)
    if not (path / "config.json").is_file():
        raise track_error(f"{method} checkpoint {path}: not a checkpoint (no config.json; expected a local "
                          f"transformers directory with {holds})")
    return path


def quiet_transformers(method: str):
    """(torch, transformers), their logs and progress bars off (the track command has its own bar)."""
    try:
        import torch
        import transformers
    except ImportError:
        raise track_error(f"--method {method} needs the transformers package: pip install 'vis2plan[siglip]'") from None
    transformers.logging.set_verbosity_error()
    transformers.utils.logging.disable_progress_bar()
    return torch, transformers


def load(method: str, path: Path, loader: Callable[[], object]):
    """``loader()``, a failure to load being a one-line error naming the checkpoint."""
    try:
        return loader()
    except (OSError, ValueError, TypeError, KeyError, RuntimeError) as e:
        raise track_error(f"{method} checkpoint {path}: cannot load ({str(e).splitlines()[0]})") from None
