"""What the closed loop, the play generator and the evaluation need from a simulator: a World.

The method's side (``grounding``) sees a world only through the first group of methods: reset to
a task's initial state with a seeded perturbation, step an action, observe camera images,
segmentation and proprioception, and move the robot by its own commanded pose.  The judge
(:meth:`World.object_states`, the simulator's own predicates) is read by the evaluation to score
a trial, never by the method.  The privileged helpers, labelled as such, live on the simulator
side: photographing goal images, the scripted oracle controller and the object states of a
stored simulator state.

Worlds are picked by name from :data:`WORLDS` (``make_world("kitchen")``); a dataset names its
world in ``data.attrs["env_name"]``.  A new world is one module and one registry line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator, Protocol

from sim.lazy import resolve

if TYPE_CHECKING:  # numpy is not imported at run time: the command line reads WORLDS
    import numpy as np


@dataclass
class GoalImage:
    """A photo of a goal, as a person would show it to the robot."""

    rgb: np.ndarray  # (H, W, 3) at the dataset's resolution
    segmentation: np.ndarray
    sim_state: dict[str, str]  # what the simulator says it shows (PRIVILEGED: checks and the oracle only)


class World(Protocol):
    """A simulated scene with a robot, its tasks and its judge."""

    #: what play.h5 records as ``data.attrs["env_name"]``
    env_name: str
    #: object name -> instance id in the segmentation images
    segmentation_ids: dict[str, int]
    #: task name -> task (see :class:`sim.task.Task`)
    tasks: dict
    #: the objects tasks are about, their states by the predicates, the scripted skills' names
    task_objects: tuple[str, ...]
    object_state_names: dict[str, tuple[str, ...]]
    skills: tuple[str, ...]
    #: the largest |action| per dimension (the policy scales its actions by them)
    action_high: tuple[float, ...]
    #: settings of ``vis2plan symbolize`` (``SymbolizeConfig`` field -> value) that this world's
    #: play is symbolized with where the command line leaves them unset; optional, {} by default
    symbolize_settings: dict
    #: settings of ``vis2plan eval`` (``EvalConfig`` field -> value: step budgets and the retry
    #: rule, in this world's control steps) where the command line leaves them unset; {} by default
    eval_settings: dict
    #: settings of the policy (``PolicyConfig`` field -> value: a wrist camera, the gain its position
    #: chunks are steered with) that training takes from the world; {} by default
    policy_settings: dict

    def play_operator(self, config=None):
        """The scripted teleoperator that records play here (``.episode(seed)``)."""

    # ---- what the method may use (a real robot has all of it)
    def reset(self, seed: int | None = None):
        """The task scene's initial state with a perturbation drawn from ``seed``; the observation."""

    def step(self, action: np.ndarray):
        """Apply one action; ``(observation, ...)``.  The observation has ``agentview_image``,
        ``agentview_segmentation``, ``robot0_eef_pos``, ``robot0_eef_quat`` and ``robot0_gripper_qpos``."""

    def apply_action(self, action: np.ndarray) -> None:
        """Apply one action without rendering (the closed loop looks only at decision points)."""

    def observe(self):
        """The observation now, as :meth:`step` returns it."""

    def grip_pos(self) -> np.ndarray:
        """The gripper's position now (proprioception, as ``robot0_eef_pos``)."""

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """``(rgb, segmentation)`` of the scene camera now."""

    def close(self) -> None:
        """Free the simulator's renderers (before the interpreter's exit tears GL down under them)."""

    def withdraw(self, rng: np.random.Generator, jitter: np.ndarray) -> Iterator[np.ndarray]:
        """Actions that open the hand, lift it and go back near the home pose (``jitter``: how far
        from home, per axis); they read only the robot's own commanded pose."""

    # ---- the judge: the simulator's own predicates (evaluation only)
    def object_states(self) -> dict[str, str | None]:
        """Each task object's state by the simulator's predicates."""

    def get_state(self) -> np.ndarray:
        """The full simulator state (flat)."""

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`."""

    # ---- privileged helpers: never part of the method
    def goal_images(self, task, seed: int) -> list[GoalImage]:
        """PRIVILEGED: photos of the task's goals, made by running the scripted skills from the
        trial's initial scene (as a person would stage the goal to show the robot)."""

    def oracle_actions(self, target: dict[str, str | None], rng: np.random.Generator) -> Iterator[np.ndarray]:
        """PRIVILEGED: scripted actions that turn the current object states toward ``target``."""

    def states_of(self, sim_state: np.ndarray) -> dict[str, str | None]:
        """PRIVILEGED: the object states a stored simulator state shows."""


#: world name -> "module:class" (or the class itself)
WORLDS = {"kitchen": "sim.kitchen.world:KitchenWorld", "libero": "sim.libero.world:LiberoWorld"}


class GoalStagingError(RuntimeError):
    """The simulator side could not stage a task's goal for its photo (a scripted skill kept
    failing); one line.  The evaluation counts such a trial as failed and notes why."""


class UnknownWorld(ValueError):
    """A world name that is not registered; one line."""


def world_class(name: str):
    """The class registered as ``name`` (its description, without starting a simulator)."""
    if name not in WORLDS:
        raise UnknownWorld(f"unknown world {name!r}; worlds are {', '.join(sorted(WORLDS))}")
    return resolve(WORLDS[name])


def check_available(name: str) -> None:
    """Raise the world's own one-line error if its simulator cannot start here (a world whose
    simulator comes from an optional install says so); before worker processes are started."""
    check = getattr(world_class(name), "check_available", None)
    if check is not None:
        check()


def make_world(name: str = "kitchen", **kwargs) -> World:
    """A new world of the registered kind ``name``."""
    return world_class(name)(**kwargs)


def symbolize_settings(name: str) -> dict:
    """The symbolize settings world ``name`` asks for (see :attr:`World.symbolize_settings`)."""
    return world_settings(name, "symbolize")


def world_settings(name: str, command: str) -> dict:
    """The settings world ``name`` asks for in ``command`` (``symbolize``, ``eval`` or ``policy``:
    its ``<command>_settings``), {} where it asks for none."""
    return dict(getattr(world_class(name), f"{command}_settings", None) or {})


def world_name_of(play) -> str:
    """The registered world a dataset was recorded in: ``env_args["world"]``, else the world whose
    ``env_name`` it names, else the kitchen (datasets from before worlds were named)."""
    name = (getattr(play, "env_args", None) or {}).get("world")
    if name:
        return name
    env_name = getattr(play, "env_name", "")
    for name in WORLDS:
        if world_class(name).env_name == env_name:
            return name
    return "kitchen"
