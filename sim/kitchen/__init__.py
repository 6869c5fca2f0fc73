"""The kitchen world: a MuJoCo scene after LIBERO's KITCHEN_SCENE9, its scripted play operator,
its tasks and its judge.  Nothing outside this package names it except the registry line in
:data:`sim.world.WORLDS`; the rest of the toolkit sees it as a :class:`sim.world.World`.

Modules::

    env        KitchenEnv: the MuJoCo scene (reset/step/render/get_state/set_state/object_states)
    predicates the simulator's own predicates (the judge) and the object states they define
    skills     the scripted sub-skills (move the bowl / pan, turn the knob)
    operator   PlayOperator: a curious teleoperator stringing sub-skills into play episodes
    tasks      TASKS: the paper's evaluation tasks
    world      KitchenWorld: the env with the World methods (and the PRIVILEGED helpers)
"""

from sim.lazy import lazy_exports

_EXPORTS = {
    "ACTION_HIGH": "sim.kitchen.env",
    "ACTION_LOW": "sim.kitchen.env",
    "KitchenEnv": "sim.kitchen.env",
    "KitchenWorld": "sim.kitchen.world",
    "OBJECT_STATES": "sim.kitchen.predicates",
    "PlayOperator": "sim.kitchen.operator",
    "SEGMENTATION_IDS": "sim.kitchen.env",
    "SKILLS": "sim.kitchen.skills",
    "TASKS": "sim.kitchen.tasks",
    "TASK_OBJECTS": "sim.kitchen.env",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
