"""The paper's evaluation tasks (LIBERO KITCHEN_SCENE9) and their checks by the simulator's predicates."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from sim.predicates import OBJECT_STATES

if TYPE_CHECKING:  # pragma: no cover
    from sim.kitchen import KitchenEnv


@dataclass(frozen=True)
class Task:
    """A task: subgoals to achieve in order; each is a partial assignment of object states."""

    name: str
    horizon: str  # "short" | "long"
    subgoals: tuple[tuple[tuple[str, str], ...], ...]
    description: str

    @property
    def goal(self) -> dict[str, str]:
        """The final goal: every subgoal's assignment (later subgoals win, though none conflict)."""
        out: dict[str, str] = {}
        for sg in self.subgoals:
            out.update(dict(sg))
        return out

    def subgoal(self, k: int) -> dict[str, str]:
        return dict(self.subgoals[k])


def _t(name, horizon, description, *subgoals) -> Task:
    return Task(name, horizon, tuple(tuple(sorted(sg.items())) for sg in subgoals), description)


TASKS: dict[str, Task] = {t.name: t for t in (
    _t("turn_on_stove", "short", "turn on the stove", {"stove": "on"}),
    _t("bowl_on_shelf", "short", "put the bowl on the shelf", {"bowl": "on_shelf"}),
    _t("bowl_on_stove", "short", "put the bowl on the stove", {"bowl": "on_stove"}),
    _t("pan_on_stove", "short", "put the pan on the stove", {"pan": "on_stove"}),
    _t("stove_pan_bowl", "long", "turn on the stove, put the pan on it, put the bowl on the shelf",
       {"stove": "on"}, {"pan": "on_stove"}, {"bowl": "on_shelf"}),
    _t("stove_bowl_pan", "long", "turn on the stove, put the bowl on it, put the pan in the shelf",
       {"stove": "on"}, {"bowl": "on_stove"}, {"pan": "in_shelf"}),
    _t("bowl_shelf_pan_shelf", "long", "put the bowl on the shelf, then the pan in the shelf",
       {"bowl": "on_shelf"}, {"pan": "in_shelf"}),
    _t("bowl_stove_pan_shelf", "long", "put the bowl on the stove, then the pan in the shelf",
       {"bowl": "on_stove"}, {"pan": "in_shelf"}),
    _t("pan_stove_bowl_shelf", "long", "put the pan on the stove, then the bowl on the shelf",
       {"pan": "on_stove"}, {"bowl": "on_shelf"}),
)}

for _task in TASKS.values():  # the task table must only use states the simulator knows
    for _obj, _state in _task.goal.items():
        assert _state in OBJECT_STATES[_obj], (_task.name, _obj, _state)


def select_tasks(spec: str) -> list[Task]:
    """``short``, ``long``, ``all`` or comma-separated task names (mixable); unknown names are errors."""
    out: list[Task] = []
    for token in [s.strip() for s in spec.split(",") if s.strip()]:
        if token in ("short", "long"):
            out += [t for t in TASKS.values() if t.horizon == token]
        elif token == "all":
            out += list(TASKS.values())
        elif token in TASKS:
            out.append(TASKS[token])
        else:
            raise ValueError(f"unknown task {token!r}; tasks are short, long, all or {', '.join(TASKS)}")
    if not out:
        raise ValueError("no tasks given; use short, long, all or task names")
    return list(dict.fromkeys(out))


def satisfied(env: "KitchenEnv", assignment: dict[str, str]) -> bool:
    """Whether the simulator's object states satisfy a partial assignment."""
    states = env.object_states()
    return all(states.get(obj) == s for obj, s in assignment.items())


class TaskProgress:
    """Tracks a task's subgoals, which must be achieved in order."""

    def __init__(self, task: Task):
        self.task = task
        self.achieved = 0

    def update(self, env: "KitchenEnv") -> bool:
        """Advance past every subgoal now satisfied (in order); True once the whole task holds."""
        while self.achieved < len(self.task.subgoals) and satisfied(env, self.task.subgoal(self.achieved)):
            self.achieved += 1
        return self.done(env)

    def done(self, env: "KitchenEnv") -> bool:
        return self.achieved == len(self.task.subgoals) and satisfied(env, self.task.goal)

    @property
    def subgoal_rate(self) -> float:
        return self.achieved / len(self.task.subgoals)
