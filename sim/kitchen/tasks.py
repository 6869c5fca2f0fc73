"""The kitchen's evaluation tasks: the paper's (LIBERO KITCHEN_SCENE9)."""

from __future__ import annotations

from sim.kitchen.predicates import OBJECT_STATES
from sim.task import Task, check_catalogue, make_task

_t = make_task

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
check_catalogue(TASKS, OBJECT_STATES)
