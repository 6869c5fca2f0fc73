"""KITCHEN_SCENE9 of LIBERO-90 as this toolkit names it: objects, states, cameras, and LIBERO itself.

A light module (no LIBERO, no MuJoCo): the command line and the World registry read the names
here without starting a simulator.  :func:`libero_modules` imports LIBERO, or says in one line
how to install it.
"""

from __future__ import annotations

import os

#: the scene's BDDL problem; every KITCHEN_SCENE9 task shares its objects, fixtures and regions
SUITE = "libero_90"
BDDL_FILE = "KITCHEN_SCENE9_turn_on_the_stove.bddl"
ENV_NAME = "LIBERO-KITCHEN_SCENE9"
SCENE = "KITCHEN_SCENE9"

#: toolkit name -> LIBERO instance name (the same names as the kitchen where they mean the same)
INSTANCES = {
    "table": "kitchen_table",
    "stove": "flat_stove_1",
    "shelf": "wooden_two_layer_shelf_1",
    "pan": "chefmate_8_frypan_1",
    "bowl": "white_bowl_1",
}
#: the stove's knob (a hinge about the vertical; LIBERO's Turnon from 0.5 rad)
KNOB_JOINT = "flat_stove_1_button"
#: the body of the table's geoms (LIBERO's arena, not one of its instances)
TABLE_BODY = "table"
#: LIBERO's robot instances, shown as one ``robot`` id (the arm, its mount and the gripper)
ROBOT_INSTANCES = ("MountedPanda0", "RethinkMount0", "PandaGripper0")
#: instance ids written in ``obs/agentview_segmentation`` (0 is background)
SEGMENTATION_IDS = {"table": 1, "stove": 2, "shelf": 3, "pan": 4, "bowl": 5, "robot": 6}
TASK_OBJECTS = ("bowl", "pan", "stove")

#: object states, in the order of ``gt/object_states``' codes, as the kitchen names them, and the
#: BDDL predicate that says each (``on_table``: resting on the table and on nothing else)
OBJECT_STATES: dict[str, tuple[str, ...]] = {
    "bowl": ("on_table", "on_stove", "on_shelf"),
    "pan": ("on_table", "on_stove", "in_shelf"),
    "stove": ("off", "on"),
}
PREDICATES: dict[tuple[str, str], tuple[str, ...]] = {
    ("bowl", "on_stove"): ("on", "white_bowl_1", "flat_stove_1_cook_region"),
    ("bowl", "on_shelf"): ("on", "white_bowl_1", "wooden_two_layer_shelf_1_top_side"),
    ("pan", "on_stove"): ("on", "chefmate_8_frypan_1", "flat_stove_1_cook_region"),
    ("pan", "in_shelf"): ("in", "chefmate_8_frypan_1", "wooden_two_layer_shelf_1_top_region"),
    # the stove is off where Turnon is false (LIBERO's Turnoff is false at the knob's rest, 0.0)
    ("stove", "on"): ("turnon", "flat_stove_1"),
}

#: the cameras recorded, at the datasets' resolution (LIBERO's datasets are 128 x 128)
AGENTVIEW = "agentview"
EYE_IN_HAND = "robot0_eye_in_hand"
IMAGE_SIZE = 128
CONTROL_HZ = 20  # LIBERO's control rate (its datasets are recorded at it)
#: ``vis2plan eval``'s settings in this world (``LiberoWorld.eval_settings``, see there; here for
#: the command line's help, which must not start LIBERO)
EVAL_SETTINGS = {"budget_short": 600, "budget_long": 2000, "retry_after": 320}

def bddl_names(attrs: dict) -> list[str]:
    """The BDDL files a dataset's ``data`` attributes name (LIBERO writes ``bddl_file_name`` and
    ``env_args["bddl_file"]``; robomimic-style files ``env_args["env_kwargs"]["bddl_file_name"]``)."""
    env_args = attrs.get("env_args") if isinstance(attrs.get("env_args"), dict) else {}
    kwargs = env_args.get("env_kwargs") if isinstance(env_args.get("env_kwargs"), dict) else {}
    found = [attrs.get("bddl_file_name"), env_args.get("bddl_file"), kwargs.get("bddl_file_name")]
    return [str(b) for b in found if isinstance(b, str) and b]


def dataset_mismatch(attrs: dict) -> str | None:
    """Why a dataset is not of KITCHEN_SCENE9 (every ``KITCHEN_SCENE9_*`` task shares its objects
    and fixtures), or None."""
    env_args = attrs.get("env_args") if isinstance(attrs.get("env_args"), dict) else {}
    if attrs.get("env_name") == ENV_NAME or env_args.get("world") == "libero":
        return None
    names = bddl_names(attrs)
    if not names:
        return ("names no BDDL problem (data.attrs bddl_file_name, or env_args bddl_file): "
                f"cannot tell whether it is {SCENE}")
    base = os.path.basename(names[0].replace("\\", "/"))
    if not base.startswith(SCENE + "_"):
        return f"it is of the BDDL problem {base}, not of {SCENE} (KITCHEN_SCENE9_*.bddl): another scene"
    return None


INSTALL_HINT = "install it with `make install-libero` (a second environment, .venv-libero) and run there"


class LiberoUnavailable(RuntimeError):
    """LIBERO (or a part of it) cannot be imported here; one line that says what to do."""


def libero_modules():
    """``(libero.libero, libero.libero.envs.env_wrapper)``, imported; :class:`LiberoUnavailable` if missing."""
    import importlib
    import logging
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    # robosuite warns on import that it has no private macro file; nothing here needs one
    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    try:
        core = importlib.import_module("libero.libero")
        envs = importlib.import_module("libero.libero.envs.env_wrapper")
    except ImportError as e:  # ModuleNotFoundError, or an asset package missing
        raise LiberoUnavailable(f"the LIBERO world needs LIBERO ({e}); {INSTALL_HINT}") from None
    return core, envs


def available() -> bool:
    """Whether LIBERO can be imported here (see :func:`libero_modules`)."""
    try:
        libero_modules()
        return True
    except LiberoUnavailable:
        return False
