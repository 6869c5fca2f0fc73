"""Settings of play-data generation (light: no simulator is imported, so the CLI can show defaults)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class OperatorConfig:
    """How the play operator behaves (defaults follow the paper's play data)."""

    min_skills: int = 5
    max_skills: int = 15
    min_pause_s: float = 0.5
    max_pause_s: float = 3.0
    hover_prob: float = 0.35  # chance that a pause is spent hovering idly instead of holding still
    rest_jitter: float = 0.0003  # std (m) of the hand's tremor while pausing
    settle_steps: int = 3  # steps after a sub-skill before its predicate is checked
    #: chance that a sub-skill is first fumbled (see :func:`sim.kitchen.skills.fumble`) and then tried
    #: again: slips and their repair are part of real play data. Off by default: with 0.25 the
    #: learned policy recovered from more missed grasps on long tasks but pushed the knob worse
    #: (see the closing note of the policy issue), so the default data stay as they were measured
    fumble_prob: float = 0.0
    #: std (metres per step) of a disturbance added to the hand's motion command at every step of
    #: a sub-skill, independently per step (as DART does): the hand strays from the scripted path
    #: and the closed-loop skill steers it back, so play shows corrections from off the path. The
    #: actions recorded are the disturbed ones, the commands the robot was given. Off by default
    perturb: float = 0.0


@dataclass
class PlayConfig:
    """Settings of ``vis2plan play``."""

    episodes: int = 40
    seed: int = 0
    image_size: int = 128
    workers: int = 1
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    #: the registered world (sim.world.WORLDS) the operator plays in
    world: str = "kitchen"
