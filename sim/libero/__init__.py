"""LIBERO's KITCHEN_SCENE9 (the paper's benchmark scene) as a world of the toolkit.

Needs LIBERO (``make install-libero``: robosuite, bddl and LIBERO's assets in a second
environment, ``.venv-libero``); the names in :mod:`sim.libero.scene` need nothing.

Public API::

    LiberoWorld          the World (sim.world.World) of KITCHEN_SCENE9
    LiberoUnavailable    LIBERO cannot be imported here (one line that says what to do)
    DecimateSettings     how far the cameras' copy of the scene simplifies its meshes
"""

from sim.lazy import lazy_exports

_EXPORTS = {
    "LiberoWorld": "sim.libero.world",
    "LiberoObservation": "sim.libero.world",
    "LiberoUnavailable": "sim.libero.scene",
    "DecimateSettings": "sim.libero.decimate",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
