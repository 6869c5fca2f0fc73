"""Simulated worlds and their play data: the World interface, play generation, the ``play.h5``
layout, tasks and their checks.  The worlds themselves are packages (``sim.kitchen``) behind
:class:`sim.world.World`, picked by name from :data:`sim.world.WORLDS`.

Public API::

    World, make_world, WORLDS       the simulator interface and its registry
    PlayConfig, generate_play       write a play.h5 of scripted play (the stage's entry point)
    PlayData, PlayWriter            read / write the play.h5 layout
    episode_preview, contact_sheet  contact sheets for people
    Task, select_tasks, TaskProgress, satisfied   evaluation tasks and their checks
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "Episode": "sim.episode",
    "EpisodeFailed": "sim.episode",
    "GoalImage": "sim.world",
    "GroundTruth": "sim.playdata",
    "OperatorConfig": "sim.play_config",
    "PlayConfig": "sim.play_config",
    "PlayData": "sim.playdata",
    "PlayDataError": "sim.playdata",
    "PlayWriter": "sim.playdata",
    "Task": "sim.task",
    "TaskProgress": "sim.task",
    "UnknownWorld": "sim.world",
    "WORLDS": "sim.world",
    "World": "sim.world",
    "contact_sheet": "sim.preview",
    "episode_preview": "sim.preview",
    "generate_play": "sim.generate",
    "make_world": "sim.world",
    "satisfied": "sim.task",
    "select_tasks": "sim.task",
    "world_class": "sim.world",
    "world_name_of": "sim.world",
    "write_png": "sim.preview",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
