"""Stage 1: play video -> stable states -> object-state clusters -> SymbolicGraph.

Public API::

    SymbolizeConfig            every setting, with documented defaults
    symbolize(play, cfg, ...)  the stage's entry point, returns Symbols
    SymbolicGraph              nodes, edges, keyframes; JSON in symbols/graph.json
    Labeler                    labels frames / new images with the discovered states
    symbol_pictures            the explanatory pictures (PNG bytes)
    SymbolizeError             bad input, with a one-line message
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "Edge": "symbolize.graph",
    "Keyframe": "symbolize.graph",
    "Labeler": "symbolize.labeler",
    "Node": "symbolize.graph",
    "ObjectInfo": "symbolize.graph",
    "SegmentationTracks": "symbolize.segmentation_tracks",
    "TRACK_SOURCES": "symbolize.tracks",
    "TrackSource": "symbolize.tracks",
    "make_tracks": "symbolize.tracks",
    "SymbolicGraph": "symbolize.graph",
    "SymbolizeConfig": "symbolize.config",
    "SymbolizeError": "symbolize.tracks",
    "Symbols": "symbolize.pipeline",
    "build_graph": "symbolize.graph",
    "check_inputs": "symbolize.pipeline",
    "symbol_pictures": "symbolize.plots",
    "symbolize": "symbolize.pipeline",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
