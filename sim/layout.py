"""The dataset keys of the ``play.h5`` layout (robomimic / LIBERO style), spelled once.

A light module (no h5py), so the command line can show them as defaults; :mod:`sim.playdata`
reads and writes the layout.
"""

IMAGE = "obs/agentview_image"
SEGMENTATION = "obs/agentview_segmentation"
EEF_POS = "obs/robot0_eef_pos"
EEF_QUAT = "obs/robot0_eef_quat"
GRIPPER = "obs/robot0_gripper_qpos"
ACTIONS = "actions"
STATES = "states"
GT_GROUP = "gt"
GT_OBJECT_STATES = "gt/object_states"
GT_SKILL = "gt/skill"
REQUIRED = (IMAGE, SEGMENTATION, ACTIONS)

#: the names under which a dataset's ``segmentation_ids`` give the robot (a floating gripper; a
#: LIBERO-style arm as ``robot``); its pixels are not an object's
ROBOT_NAMES = ("gripper", "robot")


def robot_ids(segmentation_ids: dict[str, int], objects=()) -> list[int]:
    """The segmentation ids of the robot, leaving out any name chosen as an object."""
    return [segmentation_ids[k] for k in ROBOT_NAMES if k in segmentation_ids and k not in objects]
