"""What a world's play operator records: one :class:`Episode`, or :class:`EpisodeFailed`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def state_codes(states: dict[str, str | None], last: list[int], objects, names) -> list[int]:
    """Integer codes of the objects' states (``names[obj].index(state)``); an object held or
    resting nowhere (state None) keeps its last code."""
    return [names[o].index(states[o]) if states[o] is not None else last[k] for k, o in enumerate(objects)]


class EpisodeFailed(RuntimeError):
    """The episode went wrong and must not be written."""

    def __init__(self, reason: str, skill: str | None = None):
        super().__init__(reason)
        self.reason = reason
        self.skill = skill


@dataclass
class Episode:
    """One recorded demonstration, arrays indexed by frame."""

    seed: int
    actions: list = field(default_factory=list)
    images: list = field(default_factory=list)
    segmentation: list = field(default_factory=list)
    eef_pos: list = field(default_factory=list)
    eef_quat: list = field(default_factory=list)
    gripper_qpos: list = field(default_factory=list)
    states: list = field(default_factory=list)
    object_states: list = field(default_factory=list)
    skill: list = field(default_factory=list)
    skills_run: list = field(default_factory=list)
    #: more observation streams, recorded as ``obs/<key>`` (e.g. LIBERO's eye-in-hand camera)
    extra: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.actions)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "actions": np.asarray(self.actions, np.float32),
            "agentview_image": np.asarray(self.images, np.uint8),
            "agentview_segmentation": np.asarray(self.segmentation, np.int16),
            "robot0_eef_pos": np.asarray(self.eef_pos, np.float32),
            "robot0_eef_quat": np.asarray(self.eef_quat, np.float32),
            "robot0_gripper_qpos": np.asarray(self.gripper_qpos, np.float32),
            "states": np.asarray(self.states, np.float64),
            "object_states": np.asarray(self.object_states, np.int16),
            "skill": np.asarray(self.skill, np.int16),
            **{f"obs/{k}": np.asarray(v) for k, v in self.extra.items()},
        }
