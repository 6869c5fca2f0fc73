"""The simulated kitchen: MuJoCo scene, scripted play operator, ``play.h5`` layout, evaluation tasks.

Public API::

    KitchenEnv                      Gymnasium-style env (reset/step/get_state/set_state/predicates)
    PlayConfig, generate_play       write a play.h5 of scripted play (the stage's entry point)
    PlayData, PlayWriter            read / write the play.h5 layout
    episode_preview, contact_sheet  contact sheets for people
    TASKS, Task, select_tasks, TaskProgress, satisfied   evaluation tasks and their checks
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "ACTION_HIGH": "sim.kitchen",
    "ACTION_LOW": "sim.kitchen",
    "EpisodeFailed": "sim.operator",
    "GroundTruth": "sim.playdata",
    "KitchenEnv": "sim.kitchen",
    "OBJECT_STATES": "sim.predicates",
    "OperatorConfig": "sim.play_config",
    "PlayConfig": "sim.play_config",
    "PlayData": "sim.playdata",
    "PlayDataError": "sim.playdata",
    "PlayOperator": "sim.operator",
    "PlayWriter": "sim.playdata",
    "SEGMENTATION_IDS": "sim.kitchen",
    "SKILLS": "sim.skills",
    "TASKS": "sim.tasks",
    "TASK_OBJECTS": "sim.kitchen",
    "Task": "sim.tasks",
    "TaskProgress": "sim.tasks",
    "contact_sheet": "sim.preview",
    "episode_preview": "sim.preview",
    "generate_play": "sim.generate",
    "satisfied": "sim.tasks",
    "select_tasks": "sim.tasks",
    "write_png": "sim.preview",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
