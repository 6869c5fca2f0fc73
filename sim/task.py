"""Tasks, in any world: subgoals of object states to achieve in order, judged by the simulator.

A world has a catalogue of them (:attr:`sim.world.World.tasks`); :func:`select_tasks` picks from
one by name or horizon.  The checks read the world's :meth:`~sim.world.World.object_states`: the
simulator's own predicates, the judge of an evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping

if TYPE_CHECKING:  # pragma: no cover
    from sim.world import World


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


def make_task(name: str, horizon: str, description: str, *subgoals: dict[str, str]) -> Task:
    """A task from its subgoals given as dicts (``{"stove": "on"}``), in order."""
    return Task(name, horizon, tuple(tuple(sorted(sg.items())) for sg in subgoals), description)


def check_catalogue(tasks: Mapping[str, Task], object_states: Mapping[str, tuple[str, ...]]) -> None:
    """A world's task table must use only objects and states its simulator knows."""
    for task in tasks.values():
        for obj, state in task.goal.items():
            if state not in object_states.get(obj, ()):
                raise ValueError(f"task {task.name}: {obj}={state} is not a state the simulator knows")


def select_tasks(spec: str, tasks: Mapping[str, Task]) -> list[Task]:
    """``short``, ``long``, ``all`` or comma-separated task names of the catalogue ``tasks``
    (mixable); unknown names are errors."""
    out: list[Task] = []
    for token in [s.strip() for s in spec.split(",") if s.strip()]:
        if token in ("short", "long"):
            out += [t for t in tasks.values() if t.horizon == token]
        elif token == "all":
            out += list(tasks.values())
        elif token in tasks:
            out.append(tasks[token])
        else:
            raise ValueError(f"unknown task {token!r}; tasks are short, long, all or {', '.join(tasks)}")
    if not out:
        raise ValueError("no tasks given; use short, long, all or task names")
    return list(dict.fromkeys(out))


def satisfied(world: "World", assignment: dict[str, str]) -> bool:
    """Whether the simulator's object states satisfy a partial assignment."""
    states = world.object_states()
    return all(states.get(obj) == s for obj, s in assignment.items())


class TaskProgress:
    """Tracks a task's subgoals: achieved in order (``ordered``, the per-stage protocol), or each
    counted once it has held, in any order, the task done once its final goal holds (``ordered=False``:
    the task given by its final goal only)."""

    def __init__(self, task: Task, ordered: bool = True):
        self.task = task
        self.ordered = ordered
        self.achieved = 0
        self._reached: set[int] = set()

    def update(self, world: "World") -> bool:
        """Count every subgoal now satisfied (in order, or any); True once the whole task holds."""
        if self.ordered:
            while self.achieved < len(self.task.subgoals) and satisfied(world, self.task.subgoal(self.achieved)):
                self.achieved += 1
        else:
            self._reached |= {k for k in range(len(self.task.subgoals)) if satisfied(world, self.task.subgoal(k))}
            self.achieved = len(self._reached)
        return self.done(world)

    def done(self, world: "World") -> bool:
        return (self.achieved == len(self.task.subgoals) or not self.ordered) and satisfied(world, self.task.goal)

    @property
    def subgoal_rate(self) -> float:
        return self.achieved / len(self.task.subgoals)
