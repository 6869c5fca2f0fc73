"""The scripted play operator: a curious teleoperator stringing random feasible sub-skills together.

It records only what a teleoperation log holds (images, segmentation, proprioception, actions and
the simulator state), plus the ground truth that evaluation needs (object states, running sub-skill).
An episode in which something goes wrong (an object knocked over or off the table, a sub-skill that
missed its predicate, an object moved that should not have been) raises :class:`EpisodeFailed`;
the caller discards it and draws another.
"""

from __future__ import annotations

import numpy as np

from sim.episode import Episode, EpisodeFailed, state_codes
from sim.kitchen import predicates
from sim.kitchen.env import ACTION_HIGH, TASK_OBJECTS, KitchenEnv
from sim.kitchen.skills import SKILLS, feasible_skills, fumble, run_skill, skill_effect
from sim.play_config import OperatorConfig

_OPEN = 1.0


class PlayOperator:
    """Drives a :class:`KitchenEnv` like a teleoperator and records the episode.

    Another world's operator overrides the hooks below (its skills, its fall check, its pauses,
    the extra streams it records); the episode loop and its checks stay one."""

    skills = SKILLS
    objects = TASK_OBJECTS
    state_names = predicates.OBJECT_STATES
    open_grip = _OPEN
    #: metres of hand motion per unit of an action's first three entries, and the largest entry
    #: the world takes; the disturbance of ``OperatorConfig.perturb`` is scaled and bounded by them
    metres_per_action = 1.0
    action_high = float(ACTION_HIGH[0])

    def __init__(self, env: KitchenEnv, config: OperatorConfig | None = None):
        self.env = env
        self.config = config or OperatorConfig()
        self._disturb = np.random.default_rng(0)

    # ------------------------------------------------------------------------------ the world's hooks
    def fallen(self) -> str | None:
        return predicates.off_table(self.env)

    def skill_actions(self, name: str, rng: np.random.Generator):
        return run_skill(name, self.env, rng)

    def fumble_actions(self, name: str, rng: np.random.Generator):
        return fumble(name, self.env, rng)

    def extra_streams(self, obs) -> dict[str, np.ndarray]:
        """Observation streams recorded beside the kitchen's (``obs/<key>``)."""
        return {}

    # ------------------------------------------------------------------------------ recording
    def _record_and_step(self, ep: Episode, obs, action: np.ndarray, skill_id: int):
        env = self.env
        states = env.object_states()
        codes = state_codes(states, ep.object_states[-1] if ep.object_states else [0] * len(self.objects),
                             self.objects, self.state_names)
        for key, value in self.extra_streams(obs).items():
            ep.extra.setdefault(key, []).append(value)
        ep.actions.append(np.asarray(action, np.float32))
        ep.images.append(obs.agentview_image)
        ep.segmentation.append(obs.agentview_segmentation)
        ep.eef_pos.append(obs.robot0_eef_pos)
        ep.eef_quat.append(obs.robot0_eef_quat)
        ep.gripper_qpos.append(obs.robot0_gripper_qpos)
        ep.states.append(env.get_state())
        ep.object_states.append(codes)
        ep.skill.append(skill_id)
        obs, *_ = env.step(action)
        fallen = self.fallen()
        if fallen:
            raise EpisodeFailed(f"the {fallen} fell over or off the table",
                                self.skills[skill_id] if skill_id >= 0 else None)
        return obs

    def pause(self, ep: Episode, obs, rng: np.random.Generator):
        """A random pause (skill -1): holding still, or hovering idly in free space."""
        cfg = self.config
        steps = int(round(rng.uniform(cfg.min_pause_s, cfg.max_pause_s) * 10))
        grip = _OPEN if rng.random() < 0.7 else -1.0
        if rng.random() < cfg.hover_prob:
            # idle hovering: a slow drift to a nearby point in the air, then hanging there
            target = self.env.commanded_pos() + rng.uniform([-0.04, -0.04, -0.01], [0.04, 0.04, 0.03])
            target[2] = max(target[2], 0.15)
            speed = rng.uniform(0.002, 0.005)
        else:
            target, speed = self.env.commanded_pos(), 0.0
        for _ in range(steps):
            delta = target - self.env.commanded_pos()
            n = np.linalg.norm(delta)
            a = np.zeros(7)
            a[:3] = (delta if n <= speed else delta * (speed / n)) + rng.normal(0.0, cfg.rest_jitter, 3)
            a[6] = grip
            obs = self._record_and_step(ep, obs, a, -1)
        return obs

    def disturbed(self, action: np.ndarray) -> np.ndarray:
        """``action`` with the hand's motion disturbed by ``OperatorConfig.perturb`` (unchanged at 0)."""
        if self.config.perturb <= 0:
            return action
        a = np.array(action, np.float64)
        a[:3] += self._disturb.normal(0.0, self.config.perturb / self.metres_per_action, 3)
        a[:3] = np.clip(a[:3], -self.action_high, self.action_high)  # recorded as the robot took it
        return a

    # ------------------------------------------------------------------------------ episodes
    def run_skill(self, ep: Episode, obs, name: str, rng: np.random.Generator):
        """Execute one sub-skill, recording it, and check that it achieved its predicate."""
        env = self.env
        sid = self.skills.index(name)
        before = env.object_states()
        if self.config.fumble_prob > 0 and rng.random() < self.config.fumble_prob:
            for a in self.fumble_actions(name, rng):  # recorded as part of the sub-skill under way
                obs = self._record_and_step(ep, obs, a, sid)
            if env.object_states() != before:
                raise EpisodeFailed(f"a fumbled {name} changed the scene", name)
        for a in self.skill_actions(name, rng):
            obs = self._record_and_step(ep, obs, self.disturbed(a), sid)
        for _ in range(self.config.settle_steps):
            a = np.zeros(7)
            a[6] = self.open_grip if skill_effect(name)[0] != "stove" else -self.open_grip
            obs = self._record_and_step(ep, obs, a, sid)
        after = env.object_states()
        obj, target = skill_effect(name)
        if after[obj] != target:
            raise EpisodeFailed(f"{name} left the {obj} {after[obj] or 'nowhere'}", name)
        for other in self.objects:
            if other != obj and after[other] != before[other]:
                raise EpisodeFailed(f"{name} moved the {other} ({before[other]} -> {after[other]})", name)
        ep.skills_run.append(name)
        return obs

    def episode(self, seed: int) -> Episode:
        """Record one episode of 5 to 15 random feasible sub-skills with pauses in between."""
        rng = np.random.default_rng(seed)
        self._disturb = np.random.default_rng([seed, 1])  # its own stream: the draws of rng stay as they were
        env, cfg = self.env, self.config
        obs = env.reset(seed=int(rng.integers(2**31)))
        ep = Episode(seed=seed)
        n_skills = int(rng.integers(cfg.min_skills, cfg.max_skills + 1))
        for _ in range(n_skills):
            obs = self.pause(ep, obs, rng)
            options = feasible_skills(env.object_states())
            obs = self.run_skill(ep, obs, options[int(rng.integers(len(options)))], rng)
        self.pause(ep, obs, rng)
        return ep
