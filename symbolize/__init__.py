"""Stage 1: play video -> stable states -> object-state clusters -> SymbolicGraph.

Public API::

    SymbolizeConfig            every setting, with documented defaults
    symbolize(play, cfg, ...)  the stage's entry point, returns Symbols
    SymbolicGraph              nodes, edges, keyframes; JSON in symbols/graph.json
    Labeler                    labels frames / new images with the discovered states
    symbol_pictures            the explanatory pictures (PNG bytes)
    SymbolizeError             bad input, with a one-line message
"""

from symbolize.config import SymbolizeConfig
from symbolize.graph import Edge, Keyframe, Node, ObjectInfo, SymbolicGraph, build_graph
from symbolize.labeler import Labeler
from symbolize.pipeline import Symbols, check_inputs, symbolize
from symbolize.plots import symbol_pictures
from symbolize.tracks import SegmentationTracks, SymbolizeError, TrackSource

__all__ = ["Edge", "Keyframe", "Labeler", "Node", "ObjectInfo", "SegmentationTracks", "SymbolicGraph",
           "SymbolizeConfig", "SymbolizeError", "Symbols", "TrackSource", "build_graph", "check_inputs",
           "symbol_pictures", "symbolize"]
