"""The run directory (``runs/<name>/``): where every artifact lives and how it is written.

Files are written atomically (temporary file + rename); a stage's folder of outputs is staged
beside the old one and swapped in whole, so an interrupted command never leaves a half-written
artifact.  This module is the one place that knows the file names of a run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, is_dataclass
from pathlib import Path

import tomlkit
import tomllib

from sim.files import replacing
from sim.names import BadNameError, check_name


class RunError(ValueError):
    """A run directory that lacks what a command needs; the message says what to run first."""


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` whole or not at all (its folders made; :func:`sim.files.replacing`)."""
    path = Path(path)
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise RunError(f"cannot write {path}: {parent} is a file, not a directory")
    if path.is_dir():
        raise RunError(f"cannot write {path}: it is a directory")
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, suffix="") as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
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
    if type(value).__module__ == "numpy" and hasattr(value, "item"):  # a numpy scalar
        return value.item()
    return value


# ---------------------------------------------------------------------- the artifacts' names
PLAY = "play.h5"  # the demo's play data
CONFIG = "config.toml"
GRAPH, FRAMES, LABELER, ALIASES = "graph.json", "frames.npz", "labeler.npz", "aliases.toml"
DOMAIN, PROBLEM, OPERATORS = "domain.pddl", "problem.pddl", "operators.json"
METRICS, LOSS_CURVES = "metrics.json", "loss_curves.png"
COMPARE, COMPARE_PNG = "compare.json", "compare.png"
TIMINGS, REPORT, DATASET_PREVIEW = "timings.json", "report.html", "report/dataset.png"
TASK_INIT, TASK_GOAL = "init.png", "goal.png"  # plans/tasks/<task>/: a task's scene and goal image


def plan_files(folder: str | os.PathLike, method: str) -> tuple[Path, Path]:
    """``plan_<method>.json`` and ``.png`` of ``vis2plan plan`` in ``folder``."""
    return Path(folder) / f"plan_{method}.json", Path(folder) / f"plan_{method}.png"


#: the files vis2plan writes in each folder of a run (globs, relative to the folder); anything else
#: there is the user's, and a command that would replace or remove it refuses instead
OWNED = {
    "symbols": (GRAPH, FRAMES, LABELER, "graph.png", "similarity_*.png", "clusters_*.png"),
    "pddl": (DOMAIN, PROBLEM, OPERATORS),
    "models": ("*.pt", METRICS, LOSS_CURVES),
    "plans": ("plan_*.json", "plan_*.png", "solve_*.json", COMPARE, COMPARE_PNG, "tasks/*/*"),
    "eval": ("results_*.json", "rollouts_*.png"),
}
#: what is made from the symbols, so stale when they change (folders, then config.toml sections)
DEPENDS_ON_SYMBOLS = (("pddl", "models", "plans", "eval"), ("export", "train", "train_policy", "eval"))
#: what a run directory may hold besides its folders (a new run may be made in a folder with these)
_RUN_MARKERS = (CONFIG, "symbols")


def _owned(folder: str, rel: str) -> bool:
    from fnmatch import fnmatchcase

    parts = Path(rel).parts
    return any(fnmatchcase(rel, g) and len(Path(g).parts) == len(parts) for g in OWNED.get(folder, ()))


def _files_under(root: Path) -> list[str]:
    """Every file below ``root`` (relative, sorted); hidden staging leftovers are skipped."""
    if not root.is_dir():
        return []
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")
                  if (p.is_file() or p.is_symlink()) and not p.name.startswith("."))


def _check_rel(rel: str) -> None:
    """A file name for inside a run folder: relative, no ``..``, no empty or hidden part."""
    parts = Path(rel).parts
    if (not parts or Path(rel).is_absolute() or any(p in ("", ".", "..") or p.startswith(".") for p in parts)
            or "\x00" in rel):
        raise RunError(f"refusing to write {rel!r}: not a plain file name inside the run directory")


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return (text.splitlines()[0][:120] if text else type(e).__name__)


def planner_tag(planner: str) -> str:
    """A planner's name as part of a file name: ``astar``; ``cmd-1a2b3c4d`` for a ``cmd:`` template
    (a hash of it, so two templates do not share one file)."""
    import hashlib
    import re

    if planner.startswith("cmd:"):
        return "cmd-" + hashlib.sha1(planner[4:].strip().encode()).hexdigest()[:8]
    return re.sub(r"[^A-Za-z0-9_.-]", "_", planner)


class RunDir:
    """A run directory; ``create=True`` makes it if missing (and refuses a folder of other files)."""

    def __init__(self, path: str | os.PathLike, create: bool = False):
        self.path = Path(path)
        if create:
            for parent in [self.path, *self.path.parents]:
                if parent.exists() and not parent.is_dir():
                    raise RunError(f"cannot make run directory {self.path}: {parent} is a file")
            # a folder holding only the toolkit's play file (``play --out RUN/play.h5``), or the
            # parts of an interrupted recording of it, is a new run
            held = ([p.name for p in self.path.iterdir() if not p.name.startswith(f".{PLAY}.")]
                    if self.path.is_dir() else [])
            if held and held != [PLAY] and not any((self.path / m).exists() for m in _RUN_MARKERS):
                raise RunError(f"{self.path} holds other files and is not a run directory; "
                               "choose a new or empty directory")
            try:
                self.path.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise RunError(f"cannot make run directory {self.path}: {e.strerror}") from None
        elif self.path.exists() and not self.path.is_dir():
            # say what it is: a play file given where the run was meant is a common slip
            raise RunError(f"{self.path} is a file, not a run directory"
                           + (" (a play file: `vis2plan symbolize FILE --objects ... --out RUN` makes a run of it)"
                              if self.path.suffix in (".h5", ".hdf5") else ""))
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
    def goal_cache(self) -> Path:
        """The trials' goal images, staged once (privileged, simulator side: :mod:`sim.goal_cache`)."""
        return self.cache / "goals"

    @property
    def config_path(self) -> Path:
        return self.path / CONFIG

    # ------------------------------------------------------------------ artifact paths
    @property
    def graph_path(self) -> Path:
        return self.symbols / GRAPH

    def pddl_path(self, name: str = DOMAIN) -> Path:
        """``pddl/domain.pddl`` (or ``PROBLEM``, ``OPERATORS``)."""
        return self.pddl / name

    @property
    def compare_path(self) -> Path:
        return self.plans / COMPARE

    @property
    def metrics_path(self) -> Path:
        return self.models / METRICS

    @property
    def timings_path(self) -> Path:
        return self.path / TIMINGS

    @property
    def report_path(self) -> Path:
        return self.path / REPORT

    @property
    def dataset_preview_path(self) -> Path:
        return self.path / DATASET_PREVIEW

    @property
    def tasks_dir(self) -> Path:
        return self.plans / "tasks"

    def task_dir(self, task: str) -> Path:
        """``plans/tasks/<task>/``: a task's initial scene, goal image and visual plans."""
        from sim.names import file_part

        return self.tasks_dir / file_part(task)

    def task_images(self, task: str) -> tuple[Path, Path]:
        """``(init.png, goal.png)`` of a task (segmentation files go beside them)."""
        d = self.task_dir(task)
        return d / TASK_INIT, d / TASK_GOAL

    # ------------------------------------------------------------------ typed results files
    def _read(self, path: Path, parse):
        from vis2plan.results import ResultsError

        try:
            return parse(path.read_text(), str(path))
        except (OSError, UnicodeDecodeError) as e:
            raise RunError(f"{path}: cannot be read ({_first_line(e)})") from None
        except ResultsError as e:
            raise RunError(str(e)) from None

    def write_eval(self, results, method: str, planner: str, controller: str, goals: str = "stages") -> Path:
        return atomic_write(self.eval_results(method, planner, controller, goals)[0], results.to_json())

    def read_eval(self, path: Path):
        """An :class:`~vis2plan.results.EvalResults` from one of ``eval/results_*.json``."""
        from vis2plan.results import EvalResults

        return self._read(Path(path), EvalResults.from_json)

    def eval_files(self) -> list[Path]:
        """Every ``eval/results_*.json``, sorted."""
        return sorted(self.eval.glob("results_*.json")) if self.eval.exists() else []

    @staticmethod
    def rollouts_of(results: Path) -> Path:
        """The rollout contact sheet beside an ``eval/results_<tag>.json``."""
        return results.with_name("rollouts_" + results.name[len("results_"):-len(".json")] + ".png")

    def write_compare(self, results) -> Path:
        return atomic_write(self.compare_path, results.to_json())

    def read_compare(self):
        """The :class:`~vis2plan.results.CompareResults` of ``plans/compare.json`` (None if none)."""
        from vis2plan.results import CompareResults

        return self._read(self.compare_path, CompareResults.from_json) if self.compare_path.exists() else None

    def read_metrics(self) -> dict:
        """``models/metrics.json``: held-out metrics per trained module ({} if none)."""
        from vis2plan.results import json_object

        return self._read(self.metrics_path, json_object) if self.metrics_path.exists() else {}

    def write_metrics(self, metrics: dict) -> Path:
        return atomic_write(self.metrics_path, json.dumps(metrics, indent=1))

    def read_timings(self) -> dict:
        """``timings.json``: the demo's seconds and status per stage ({} if none)."""
        from vis2plan.results import json_object

        return self._read(self.timings_path, json_object) if self.timings_path.exists() else {}

    def write_timings(self, timings: dict) -> Path:
        return atomic_write(self.timings_path, json.dumps(timings, indent=1))

    # ------------------------------------------------------------------ config.toml
    def config(self) -> dict:
        if not self.config_path.exists():
            return {}
        try:
            return tomllib.loads(self.config_path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise RunError(f"{self.config_path}: not valid TOML ({e})") from None

    def update_config(self, section: str, settings) -> None:
        """Record a stage's settings (a dataclass or dict) under ``[section]``; the rest of the
        file, a user's comments included, is kept as it is (tomlkit edits it in place)."""
        self.config()  # a damaged file is reported, not overwritten
        doc = tomlkit.parse(self.config_path.read_text()) if self.config_path.exists() else tomlkit.document()
        doc[section] = _plain(settings)
        atomic_write(self.config_path, tomlkit.dumps(doc))

    def drop_config(self, *sections: str) -> list[str]:
        """Remove ``[section]``s (settings of artifacts that were removed); returns those removed."""
        if not self.config_path.exists():
            return []
        doc = tomlkit.parse(self.config_path.read_text())
        gone = [s for s in sections if s in doc]
        for s in gone:
            del doc[s]
        if gone:
            atomic_write(self.config_path, tomlkit.dumps(doc))
        return gone

    # ------------------------------------------------------------------ user files
    def foreign_files(self, name: str, keep: tuple[str, ...] = ()) -> list[str]:
        """Files in ``RUN/name/`` that vis2plan did not write (and are not in ``keep``); none when
        ``RUN/name`` is a link (the link goes, what it points to stays, see :meth:`invalidate`)."""
        if (self.path / name).is_symlink():
            return []
        return [f for f in _files_under(self.path / name) if f not in keep and not _owned(name, f)]

    def _refuse_foreign(self, name: str, keep: tuple[str, ...] = ()) -> None:
        foreign = self.foreign_files(name, keep)
        if foreign:
            more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
            raise RunError(f"{self.path / name} holds files vis2plan did not write ({', '.join(foreign[:3])}{more}); "
                           "move them elsewhere first")

    def check_symbols_can_change(self) -> None:
        """Refuse (one line) before any work when new symbols could not remove the artifacts made
        from the old ones, because a folder of them holds user files."""
        for name in DEPENDS_ON_SYMBOLS[0]:
            self._refuse_foreign(name)

    def invalidate(self, folders: tuple[str, ...], sections: tuple[str, ...]) -> list[str]:
        """Remove what vis2plan wrote in ``folders`` and the config ``sections`` (stale artifacts);
        refuses, removing nothing, when one of the folders holds user files.  Returns what went."""
        for name in folders:
            self._refuse_foreign(name)
        gone = []
        for name in folders:
            if (self.path / name).is_symlink():  # a folder shared with another run: unlinked, never emptied
                (self.path / name).unlink()
                gone.append(f"{name}/ (a link)")
            elif (self.path / name).exists():
                shutil.rmtree(self.path / name)
                gone.append(f"{name}/")
        return gone + [f"[{s}] in config.toml" for s in self.drop_config(*sections)]

    # ------------------------------------------------------------------ staged folders
    def replace_folder(self, name: str, files: dict[str, bytes | str], keep: tuple[str, ...] = ()) -> Path:
        """Write ``files`` as the new content of ``RUN/name/``, swapped in whole; files named in
        ``keep`` (user-written, like aliases.toml) are carried over from the old folder."""
        final = self.path / name
        for rel in files:
            _check_rel(rel)
        self._refuse_foreign(name, keep)
        stage = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=self.path))
        try:
            for rel, data in files.items():
                p = stage / rel
                if stage.resolve() not in p.resolve().parents:  # belt and braces for _check_rel
                    raise RunError(f"refusing to write {rel!r} outside {final}")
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
    def save_symbols(self, symbols, pictures: dict[str, bytes], play_path: str) -> list[str]:
        """Write ``RUN/symbols/``; when the graph or the frame labels differ from those already
        there, what was made from the old ones (PDDL, models, plans, results) is removed.
        Returns what was removed as stale (nothing when the symbols are the same)."""
        import numpy as np

        from symbolize.npzio import npz_bytes

        frames = {"objects": np.array(symbols.objects), **symbols.frame_labels}
        files: dict[str, bytes | str] = {
            GRAPH: symbols.graph.to_json(),
            FRAMES: npz_bytes(frames),
            LABELER: symbols.labeler.to_bytes(),
        }
        files.update(pictures)
        old = {f: (self.symbols / f).read_bytes() for f in (GRAPH, FRAMES) if (self.symbols / f).is_file()}
        same = all(old.get(f) == (files[f].encode() if isinstance(files[f], str) else files[f])
                   for f in (GRAPH, FRAMES))
        if not same:  # refuse before anything is written when a dependent folder holds user files
            self.check_symbols_can_change()
        self.replace_folder("symbols", files, keep=(ALIASES,))
        gone = [] if same else self.invalidate(*DEPENDS_ON_SYMBOLS)
        settings = _plain(symbols.config)
        settings["play"] = str(Path(play_path).resolve())
        self.update_config("symbolize", settings)
        return gone

    def require_symbols(self) -> None:
        if not self.graph_path.exists():
            raise RunError(f"{self.path} has no symbols (no symbols/graph.json); run vis2plan symbolize first")

    def graph(self):
        from symbolize.graph import SymbolicGraph

        self.require_symbols()
        try:
            return SymbolicGraph.from_json(self.graph_path.read_text())
        except ValueError as e:
            raise RunError(f"{self.symbols / 'graph.json'}: {e}") from None

    def labeler(self):
        from symbolize.labeler import Labeler

        self.require_symbols()
        f = self.symbols / LABELER
        try:
            return Labeler.from_file(f)
        except Exception as e:  # a damaged, truncated or foreign file: say which, never a traceback
            raise RunError(f"{f}: cannot be read ({_first_line(e)}); run vis2plan symbolize again") from None

    def frame_labels(self) -> tuple[list[str], dict]:
        """``(objects, {episode: (T, K) state indices})`` from ``symbols/frames.npz``."""
        import numpy as np

        self.require_symbols()
        f = self.symbols / FRAMES
        try:
            with np.load(f, allow_pickle=False) as z:
                objects = [str(o) for o in z["objects"]]
                labels = {k: np.asarray(z[k]) for k in z.files if k != "objects"}
        except Exception as e:  # as for labeler.npz
            raise RunError(f"{f}: cannot be read ({_first_line(e)}); run vis2plan symbolize again") from None
        bad = [k for k, v in labels.items() if v.ndim != 2 or v.shape[1] != len(objects) or v.dtype.kind not in "iu"]
        if bad:
            raise RunError(f"{f}: the labels of {bad[0]} are not (frames, {len(objects)}) integers; "
                           "run vis2plan symbolize again")
        return objects, labels

    def play_path(self) -> Path:
        p = self.config().get("symbolize", {}).get("play")
        if not p:
            raise RunError(f"{self.config_path} does not say which play.h5 was symbolized")
        return Path(p)

    # ------------------------------------------------------------------ results
    def solve_result(self, planner: str, encoding: str) -> Path:
        """``plans/solve_<planner>_<encoding>.json``; each ``cmd:`` template gets its own file."""
        return self.plans / f"solve_{planner_tag(planner)}_{encoding}.json"

    def eval_results(self, method: str, planner: str, controller: str, goals: str = "stages") -> tuple[Path, Path]:
        """``eval/results_<tag>.json`` and ``eval/rollouts_<tag>.png`` of one eval setting (the tag
        ends in ``_final`` for tasks given by their final goal image only)."""
        tag = "" if goals == "stages" else f"_{goals}"
        results = self.eval / f"results_{method}_{planner_tag(planner)}_{controller}{tag}.json"
        return results, self.rollouts_of(results)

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
        f = self.symbols / ALIASES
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
            for state, alias in states.items():
                try:
                    check_name(alias, f"alias of {obj}.{state}")
                except BadNameError as e:
                    raise RunError(f"{f}: {e}") from None
            out[obj] = dict(states)
        return out
