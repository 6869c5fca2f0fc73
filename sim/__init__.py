"""The simulated kitchen: MuJoCo scene, scripted play operator, ``play.h5`` layout, evaluation tasks.

Public API::

    KitchenEnv                      Gymnasium-style env (reset/step/get_state/set_state/predicates)
    PlayConfig, generate_play       write a play.h5 of scripted play (the stage's entry point)
    PlayData, PlayWriter            read / write the play.h5 layout
    episode_preview, contact_sheet  contact sheets for people
    TASKS, Task, select_tasks, TaskProgress, satisfied   evaluation tasks and their checks
"""

from sim.generate import PlayConfig, generate_play
from sim.kitchen import ACTION_HIGH, ACTION_LOW, SEGMENTATION_IDS, TASK_OBJECTS, KitchenEnv
from sim.operator import EpisodeFailed, OperatorConfig, PlayOperator
from sim.playdata import GroundTruth, PlayData, PlayDataError, PlayWriter
from sim.predicates import OBJECT_STATES
from sim.preview import contact_sheet, episode_preview, write_png
from sim.skills import SKILLS
from sim.tasks import TASKS, Task, TaskProgress, satisfied, select_tasks

__all__ = [
    "ACTION_HIGH", "ACTION_LOW", "OBJECT_STATES", "SEGMENTATION_IDS", "SKILLS", "TASKS", "TASK_OBJECTS",
    "EpisodeFailed", "GroundTruth", "KitchenEnv", "OperatorConfig", "PlayConfig", "PlayData",
    "PlayDataError", "PlayOperator", "PlayWriter", "Task", "TaskProgress", "contact_sheet",
    "episode_preview", "generate_play", "satisfied", "select_tasks", "write_png",
]
