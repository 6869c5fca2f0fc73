"""Typed results files of a run: what ``eval``, ``compare``, ``train`` and the demo write.

Each type writes and reads its own JSON (``to_json`` / ``from_json``); :class:`vis2plan.rundir.RunDir`
knows where each file lives (``run.write_eval(...)``, ``run.read_compare()``...).  A damaged file
is a one-line :class:`~vis2plan.rundir.RunError`, never a traceback.
"""

from __future__ import annotations

import json
from dataclasses import MISSING, asdict, dataclass, field, fields


class ResultsError(ValueError):
    """A results file that cannot be read as its type; one line."""


def json_object(text: str, what: str) -> dict:
    """A JSON object (``models/metrics.json``, ``timings.json``, or the start of a typed file)."""
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ResultsError(f"{what}: not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{what}: expected a JSON object")
    return data


@dataclass
class EvalResults:
    """``eval/results_<method>_<planner>_<controller>.json``: one eval setting's success per task."""

    planner: str
    policy: str  # "learned" or "oracle (privileged scripted controller)"
    method: str
    seed: int
    retry_after: int
    views: int
    #: per task: name, horizon, trials, success_rate, subgoal_rate, mean_steps, ... (see grounding.closed_loop.summarize)
    tasks: list[dict] = field(default_factory=list)
    #: the world evaluated in (files from before worlds were named are the kitchen's)
    world: str = "kitchen"
    #: how the tasks' goals were given (grounding.config.GOAL_MODES; files from before are "stages")
    goals: str = "stages"

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1)

    @classmethod
    def from_json(cls, text: str, what: str = "eval results") -> "EvalResults":
        data = json_object(text, what)
        missing = [f.name for f in fields(cls) if f.name not in data
                   and f.default is MISSING and f.default_factory is MISSING]
        if missing:
            raise ResultsError(f"{what}: no '{missing[0]}'")
        if not isinstance(data.get("tasks", []), list) or not all(isinstance(t, dict) for t in data.get("tasks", [])):
            raise ResultsError(f"{what}: 'tasks' is not a list of rows")
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})

    @property
    def is_oracle(self) -> bool:
        """Whether the privileged scripted controller, not the learned policy, acted."""
        return str(self.policy).startswith("oracle")

    def horizon_means(self) -> dict[str, float]:
        """Mean success rate per horizon (short, long) over the tasks evaluated."""
        out = {}
        for h in ("short", "long"):
            sel = [r["success_rate"] for r in self.tasks if r.get("horizon") == h]
            if sel:
                out[h] = sum(sel) / len(sel)
        return out


@dataclass
class CompareResults:
    """``plans/compare.json``: one row per (query, planner, encoding), see :func:`planners.compare`."""

    rows: list[dict] = field(default_factory=list)

    def to_json(self) -> str:
        return json.dumps({"rows": self.rows}, indent=1)

    @classmethod
    def from_json(cls, text: str, what: str = "compare results") -> "CompareResults":
        rows = json_object(text, what).get("rows")
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ResultsError(f"{what}: no 'rows' list")
        return cls(rows)

