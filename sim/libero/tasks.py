"""The paper's evaluation tasks in KITCHEN_SCENE9 (its Table 1): 4 short and 5 long.

They are the kitchen's tasks (:mod:`sim.kitchen.tasks`, which copies them from the paper), here
checked against the object states LIBERO's BDDL predicates say (:data:`sim.libero.scene.OBJECT_STATES`).
"""

from __future__ import annotations

from sim.kitchen.tasks import TASKS as _PAPER_TASKS
from sim.libero.scene import OBJECT_STATES
from sim.task import Task, check_catalogue

TASKS: dict[str, Task] = dict(_PAPER_TASKS)
check_catalogue(TASKS, OBJECT_STATES)

#: the paper's Table 1 (Vis2Plan, CoRL 2025: LIBERO KITCHEN_SCENE9, mean over 5 seeds), per task of
#: this catalogue; GSR's and UVD-graph's long tasks are reported as an average only ("long")
PAPER_TABLE: dict[str, dict[str, float]] = {
    "Vis2Plan": {"turn_on_stove": 0.78, "bowl_on_shelf": 0.94, "bowl_on_stove": 0.94, "pan_on_stove": 0.32,
                 "stove_pan_bowl": 0.14, "stove_bowl_pan": 0.24, "bowl_shelf_pan_shelf": 0.72,
                 "bowl_stove_pan_shelf": 0.56, "pan_stove_bowl_shelf": 0.82},
    "GC-Diffusion": {"turn_on_stove": 0.70, "bowl_on_shelf": 0.81, "bowl_on_stove": 0.92, "pan_on_stove": 0.34,
                     "stove_pan_bowl": 0.02, "stove_bowl_pan": 0.04, "bowl_shelf_pan_shelf": 0.14,
                     "bowl_stove_pan_shelf": 0.28, "pan_stove_bowl_shelf": 0.14},
    "GSR": {"turn_on_stove": 0.00, "bowl_on_shelf": 0.81, "bowl_on_stove": 0.00, "pan_on_stove": 0.35, "long": 0.00},
    "UVD-graph": {"turn_on_stove": 0.58, "bowl_on_shelf": 0.36, "bowl_on_stove": 0.00, "pan_on_stove": 0.36,
                  "long": 0.08},
}


def paper_average(row: dict[str, float], horizon: str) -> float:
    """A paper row's short- or long-horizon average (its own where it reports only that)."""
    if horizon in row:
        return row[horizon]
    return sum(row[t.name] for t in TASKS.values() if t.horizon == horizon) / \
        sum(t.horizon == horizon for t in TASKS.values())
