"""The scripted, curious teleoperator in LIBERO's KITCHEN_SCENE9: the kitchen's play operator
(random feasible sub-skills with pauses, every sub-skill checked against the predicates) with
LIBERO's skills, its fall check, OSC pauses and the eye-in-hand and joint streams recorded too."""

from __future__ import annotations

import numpy as np

from sim.kitchen.operator import PlayOperator
from sim.libero import scene, skills
from sim.libero.world import LiberoWorld


class LiberoPlayOperator(PlayOperator):
    """Drives a :class:`LiberoWorld` like a teleoperator and records the episode."""

    open_grip = skills.OPEN
    metres_per_action = skills.OSC_STEP
    action_high = 1.0

    def __init__(self, env: LiberoWorld, config=None):
        super().__init__(env, config)
        if self.config.fumble_prob > 0:
            raise scene.LiberoUnavailable("fumbles are not scripted in LIBERO yet: play with --fumbles 0")

    def fallen(self) -> str | None:
        return self.env.off_table()

    def skill_actions(self, name: str, rng: np.random.Generator):
        return skills.run_skill(name, self.env, rng)

    def extra_streams(self, obs) -> dict[str, np.ndarray]:
        return {"robot0_eye_in_hand_image": obs.robot0_eye_in_hand_image, "robot0_joint_pos": obs.robot0_joint_pos}

    def pause(self, ep, obs, rng: np.random.Generator):
        """A random pause (skill -1): holding still, or drifting idly to a nearby point in the air."""
        cfg, world = self.config, self.env
        steps = int(round(rng.uniform(cfg.min_pause_s, cfg.max_pause_s) * world.control_hz))
        grip = self.open_grip if rng.random() < 0.7 else -self.open_grip
        here = world.eef_pos()
        if rng.random() < cfg.hover_prob:
            target = here + rng.uniform([-0.04, -0.04, -0.01], [0.04, 0.04, 0.03])
            target[2] = max(target[2], world.table_top() + 0.15)
            gain = rng.uniform(0.08, 0.2)  # slow
        else:
            target, gain = here, 0.05
        for _ in range(steps):
            a = np.zeros(7)
            a[:3] = np.clip((target - world.eef_pos()) / gain + rng.normal(0.0, cfg.rest_jitter / skills.OSC_STEP, 3),
                            -1.0, 1.0)
            a[6] = grip
            obs = self._record_and_step(ep, obs, a, -1)
        return obs
