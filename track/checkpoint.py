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
    for weights in sorted(path.glob("*.safetensors")):  # said before the seconds of importing transformers
        why = safetensors_problem(weights)
        if why:
            raise track_error(f"{method} checkpoint {path}: {weights.name} is not a safetensors file ({why})")
    return path


def safetensors_problem(path: Path) -> str:
    """What is wrong with the safetensors file ``path`` by its header alone ("" if nothing): the
    header's length (8 bytes, little-endian), its JSON, and every tensor's bytes within the file."""
    import json

    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) < 8:
            return f"{size} bytes, shorter than its header"
        n = int.from_bytes(head, "little")
        if n > min(size - 8, 100 << 20):
            return f"its header claims {n} bytes of a {size}-byte file"
        try:
            header = json.loads(f.read(n))
        except (UnicodeDecodeError, json.JSONDecodeError):
            return "its header is not JSON"
    if not isinstance(header, dict):
        return "its header is not a JSON object"
    data = size - 8 - n
    for name, t in header.items():
        if name == "__metadata__":
            continue
        off = t.get("data_offsets") if isinstance(t, dict) else None
        if not (isinstance(off, list) and len(off) == 2 and all(isinstance(o, int) for o in off)
                and 0 <= off[0] <= off[1] <= data):
            return f"tensor {name[:60]!r} lies outside the file's {data} bytes of data (truncated?)"
    return ""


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
    except Exception as e:  # noqa: BLE001 - safetensors' own error is none of the built-in ones
        if not isinstance(e, (OSError, ValueError, TypeError, KeyError, RuntimeError)) and \
                not type(e).__module__.startswith("safetensors"):
            raise
        first = (str(e).splitlines() or [type(e).__name__])[0]
        raise track_error(f"{method} checkpoint {path}: cannot load ({first})") from None
