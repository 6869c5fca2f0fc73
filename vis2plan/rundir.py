"""The run directory (``runs/<name>/``): where every artifact lives and how it is written.

Files are written atomically (temporary file + rename); a stage's folder of outputs is staged
beside the old one and swapped in whole, so an interrupted command never leaves a half-written
artifact.  This module is the one place that knows the file names of a run.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import tomllib
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np
import tomli_w

from symbolize.npzio import npz_bytes


class RunError(ValueError):
    """A run directory that lacks what a command needs; the message says what to run first."""


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _plain(value):
    """Dataclasses and tuples as TOML-able dicts and lists (None values are left out)."""
    if is_dataclass(value):
        value = asdict(value)
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


class RunDir:
    """A run directory; ``create=True`` makes it if missing."""

    def __init__(self, path: str | os.PathLike, create: bool = False):
        self.path = Path(path)
        if create:
            if self.path.exists() and not self.path.is_dir():
                raise RunError(f"run directory {self.path} is a file")
            self.path.mkdir(parents=True, exist_ok=True)
        elif not self.path.is_dir():
            raise RunError(f"run directory {self.path} does not exist")

    # ------------------------------------------------------------------ layout
    @property
    def symbols(self) -> Path:
        return self.path / "symbols"

    @property
    def pddl(self) -> Path:
        return self.path / "pddl"

    @property
    def models(self) -> Path:
        return self.path / "models"

    @property
    def plans(self) -> Path:
        return self.path / "plans"

    @property
    def eval(self) -> Path:
        return self.path / "eval"

    @property
    def cache(self) -> Path:
        return self.path / "cache"

    @property
    def config_path(self) -> Path:
        return self.path / "config.toml"

    # ------------------------------------------------------------------ config.toml
    def config(self) -> dict:
        if not self.config_path.exists():
            return {}
        try:
            return tomllib.loads(self.config_path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise RunError(f"{self.config_path}: not valid TOML ({e})") from None

    def update_config(self, section: str, settings) -> None:
        """Record a stage's settings (a dataclass or dict) under ``[section]``."""
        cfg = self.config()
        cfg[section] = _plain(settings)
        atomic_write(self.config_path, tomli_w.dumps(cfg))

    # ------------------------------------------------------------------ staged folders
    def replace_folder(self, name: str, files: dict[str, bytes | str], keep: tuple[str, ...] = ()) -> Path:
        """Write ``files`` as the new content of ``RUN/name/``, swapped in whole; files named in
        ``keep`` (user-written, like aliases.toml) are carried over from the old folder."""
        final = self.path / name
        stage = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=self.path))
        try:
            for rel, data in files.items():
                p = stage / rel
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(data.encode() if isinstance(data, str) else data)
            for rel in keep:
                if (final / rel).exists() and rel not in files:
                    shutil.copy2(final / rel, stage / rel)
            os.chmod(stage, 0o755)
            old = None
            if final.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{name}.old.", dir=self.path))
                os.rmdir(old)
                os.replace(final, old)
            os.replace(stage, final)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise
        return final

    # ------------------------------------------------------------------ symbols
    def save_symbols(self, symbols, pictures: dict[str, bytes], play_path: str) -> Path:
        frames = {"objects": np.array(symbols.objects), **symbols.frame_labels}
        files: dict[str, bytes | str] = {
            "graph.json": symbols.graph.to_json(),
            "frames.npz": npz_bytes(frames),
            "labeler.npz": symbols.labeler.to_bytes(),
        }
        files.update(pictures)
        out = self.replace_folder("symbols", files, keep=("aliases.toml",))
        settings = _plain(symbols.config)
        settings["play"] = str(Path(play_path).resolve())
        self.update_config("symbolize", settings)
        return out

    def require_symbols(self) -> None:
        if not (self.symbols / "graph.json").exists():
            raise RunError(f"{self.path} has no symbols (no symbols/graph.json); run vis2plan symbolize first")

    def graph(self):
        from symbolize.graph import SymbolicGraph

        self.require_symbols()
        try:
            return SymbolicGraph.from_json((self.symbols / "graph.json").read_text())
        except ValueError as e:
            raise RunError(f"{self.symbols / 'graph.json'}: {e}") from None

    def labeler(self):
        from symbolize.labeler import Labeler

        self.require_symbols()
        return Labeler.from_file(self.symbols / "labeler.npz")

    def frame_labels(self) -> tuple[list[str], dict[str, np.ndarray]]:
        self.require_symbols()
        with np.load(self.symbols / "frames.npz") as z:
            objects = [str(o) for o in z["objects"]]
            return objects, {k: z[k] for k in z.files if k != "objects"}

    def play_path(self) -> Path:
        p = self.config().get("symbolize", {}).get("play")
        if not p:
            raise RunError(f"{self.config_path} does not say which play.h5 was symbolized")
        return Path(p)

    # ------------------------------------------------------------------ models
    def model_path(self, name: str) -> Path:
        return self.models / f"{name}.pt"

    def load_checkpoint(self, name: str) -> dict:
        import torch

        p = self.model_path(name)
        if not p.exists():
            raise RunError(f"{self.path} has no trained {name} (models/{name}.pt); run vis2plan train {self.path} first")
        try:
            return torch.load(p, map_location="cpu", weights_only=True)
        except Exception as e:  # a damaged or foreign file
            raise RunError(f"{p}: cannot load ({str(e).splitlines()[0]})") from None

    def grounding_models(self):
        from grounding import Models

        return Models.from_checkpoints(self.load_checkpoint("predictor"), self.load_checkpoint("reachability"))

    def aliases(self) -> dict[str, dict[str, str]]:
        """``symbols/aliases.toml``: ``bowl.s2 = "on_stove"`` -> ``{"bowl": {"s2": "on_stove"}}``."""
        f = self.symbols / "aliases.toml"
        if not f.exists():
            return {}
        try:
            raw = tomllib.loads(f.read_text())
        except tomllib.TOMLDecodeError as e:
            raise RunError(f"{f}: not valid TOML ({e}); write lines like bowl.s2 = \"on_stove\"") from None
        out: dict[str, dict[str, str]] = {}
        for obj, states in raw.items():
            if not isinstance(states, dict) or not all(isinstance(v, str) for v in states.values()):
                raise RunError(f"{f}: '{obj}' must map states to names, e.g. {obj}.s0 = \"on_table\"")
            out[obj] = dict(states)
        return out
