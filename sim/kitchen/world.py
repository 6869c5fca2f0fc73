"""The kitchen as a :class:`sim.world.World`: the MuJoCo scene, its tasks, its judge and, kept
apart and labelled, the privileged helpers (goal photos, the scripted oracle, stored-state labels)."""

from __future__ import annotations

from typing import Iterator

import numpy as np

from sim.kitchen.env import ACTION_HIGH, HOME_POS, SEGMENTATION_IDS, TASK_OBJECTS, KitchenEnv
from sim.kitchen.predicates import OBJECT_STATES
from sim.kitchen.skills import SKILLS, goto, hold, run_skill, skill_effect
from sim.kitchen.tasks import TASKS
from sim.world import GoalImage


class KitchenWorld(KitchenEnv):
    """The kitchen of :mod:`sim.kitchen.env` with the World methods."""

    env_name = "Vis2PlanKitchen-v1"  # as recorded in play.h5's data.attrs["env_name"]
    segmentation_ids = dict(SEGMENTATION_IDS)
    tasks = TASKS
    task_objects = tuple(TASK_OBJECTS)
    object_state_names = OBJECT_STATES
    skills = tuple(SKILLS)
    action_high = tuple(float(v) for v in ACTION_HIGH)  # |action| bounds per dimension
    #: a lower peak prominence (0.3, not 0.6): the pauses of 0.5 s the operator makes, often hovering,
    #: stand out from the motion around them by less than 0.6 of S_t, and the extra peaks a lower
    #: bar lets through in one stable state are merged as its repeats; the objects' parts (the
    #: knob: a stove under the pan shows its state by nothing else).  Measured over 15 fumbled and 9
    #: unfumbled play sets of new seeds (docs/symbolize.md)
    symbolize_settings = {"min_prominence": 0.3, "state_parts": True}

    def __init__(self, image_size: int = 128, render: bool = True):
        super().__init__(image_size=image_size, render=render)
        self._scratch: KitchenEnv | None = None

    def robot_files(self, out) -> tuple:
        """``out/robot.xml`` (the floating gripper alone) and ``out/camera.json`` (the agentview
        camera's calibration): what ``vis2plan track --robot-model --camera`` needs to render the
        hand from the play's proprioception. The right finger's joint is written negated, as the
        play records it (``robot0_gripper_qpos``, robosuite's convention)."""
        from sim.robot_files import robot_mjcf, write_robot_files
        from track.robot import camera_of_model

        m = self.model
        hand = [g for g in range(m.ngeom) if self._geom_instance[g] == SEGMENTATION_IDS["gripper"]
                and m.geom_group[g] <= 2 and m.geom_rgba[g][3] > 0]
        xml = robot_mjcf(m, self.data, hand, "vis2plan_kitchen_gripper", flip_joints=("finger_right_joint",))
        return write_robot_files(out, xml, camera_of_model(m, self.data, "agentview", self.image_size, self.image_size))

    def play_operator(self, config=None):
        """The scripted, curious teleoperator that records play in this world."""
        from sim.kitchen.operator import PlayOperator

        return PlayOperator(self, config)

    # ------------------------------------------------------------------ the robot's own motion
    def withdraw(self, rng: np.random.Generator, jitter: np.ndarray) -> Iterator[np.ndarray]:
        """Open the hand, lift it and go back to the home pose, ``jitter`` away (the policy then
        tries again from the kind of state play segments start in)."""
        yield from hold(self, 3, 1.0)
        up = self.commanded_pos().copy()
        up[2] = HOME_POS[2]
        yield from goto(self, rng, up, 1.0, 0.03, tol=0.01, yaw=self.commanded_yaw(), max_steps=20)
        # a deterministic policy repeats itself from the same pose: each retry starts elsewhere
        home = HOME_POS + rng.uniform(-1, 1, 3) * jitter
        yield from goto(self, rng, home, 1.0, 0.03, tol=0.01, max_steps=30)

    # ------------------------------------------------------------------ privileged helpers
    def goal_images(self, task, seed: int) -> list[GoalImage]:
        """PRIVILEGED: from the trial's initial scene, the scripted operator achieves each subgoal
        in turn and the camera takes a picture (as a person would, to show the robot the goal)."""
        self.reset(seed)
        rng = np.random.default_rng(seed + 7919)
        out = []
        for k in range(len(task.subgoals)):
            for obj, state in task.subgoal(k).items():
                if self.object_states()[obj] == state:
                    continue
                name = next(s for s in SKILLS if skill_effect(s) == (obj, state))
                for a in run_skill(name, self, rng):
                    self.step(a)
                for _ in range(5):
                    self.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))
            # the hand withdraws out of the way before the photo
            for _ in range(40):
                delta = np.array([0.0, -0.05, 0.32]) - self.commanded_pos()
                n = np.linalg.norm(delta)
                a = np.zeros(7)
                a[:3] = delta if n < 0.03 else delta * 0.03 / n
                a[6] = 1.0
                self.step(a)
            rgb, seg = self.render()
            out.append(GoalImage(rgb, seg, self.object_states()))
        return out

    def oracle_actions(self, target: dict[str, str | None], rng: np.random.Generator) -> Iterator[np.ndarray]:
        """PRIVILEGED: the scripted sub-skill that turns the current object states into ``target``."""
        now = self.object_states()
        for obj, state in target.items():
            if state is None or now.get(obj) == state or now.get(obj) is None:
                continue
            name = next((s for s in SKILLS if skill_effect(s) == (obj, state)), None)
            if name is None:
                continue
            yield from run_skill(name, self, rng)
            return
        for _ in range(3):
            yield np.array([0, 0, 0, 0, 0, 0, 1.0])

    def states_of(self, sim_state: np.ndarray) -> dict[str, str | None]:
        """PRIVILEGED: the object states a stored simulator state shows (in a scratch copy)."""
        if self._scratch is None:
            self._scratch = KitchenEnv(render=False)
        self._scratch.set_state(sim_state)
        return self._scratch.object_states()
