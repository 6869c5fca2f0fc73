"""What a planner returns, in graph terms, and its JSON form (``vis2plan solve --json``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

STATUSES = ("solved", "unsolvable", "timeout", "error", "invalid")  # invalid: a plan that fails validation


@dataclass
class PlanStep:
    action: str
    state: dict[str, str]  # the state after the action
    observed: bool  # whether that state combination was ever seen in the data
    node: str | None = None  # graph node of that state, if any


@dataclass
class PlanResult:
    planner: str
    encoding: str
    status: str
    init: dict[str, str]
    goal: dict[str, str]
    plan: list[PlanStep] = field(default_factory=list)
    time_s: float = 0.0
    message: str = ""
    valid: bool | None = None
    validated_by: list[str] = field(default_factory=list)
    expanded: int | None = None  # A* only
    validate_s: float = 0.0  # replay and unified-planning's validator, after the planner's time_s

    @property
    def length(self) -> int | None:
        return len(self.plan) if self.status == "solved" else None

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    def states(self) -> list[dict[str, str]]:
        """Initial state, then the state after every step."""
        return [self.init] + [s.state for s in self.plan]

    def to_dict(self) -> dict:
        return {
            "planner": self.planner, "encoding": self.encoding, "status": self.status, "length": self.length,
            "time_s": round(self.time_s, 6), "validate_s": round(self.validate_s, 6),
            "plan": [{"action": s.action, "state": s.state, "observed": s.observed, "node": s.node} for s in self.plan],
            "message": self.message,
            "init": self.init, "goal": self.goal, "valid": self.valid, "validated_by": self.validated_by,
            "expanded": self.expanded,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)
