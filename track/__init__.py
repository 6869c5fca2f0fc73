"""Object masks from RGB alone, for play data without a simulator's segmentation.

``vis2plan track`` marks (:mod:`track.marks`) -> a tracking method (:data:`track.run.METHODS`;
``propagate``, :mod:`track.propagate`, the weight-free default; ``owlv2``, :mod:`track.detect`;
``sam2``, :mod:`track.sam2video`) -> a copy of the dataset with the
masks as its segmentation (:mod:`track.run`), which ``symbolize`` reads as it reads a simulator's.
"""

from sim.lazy import lazy_exports

__getattr__ = lazy_exports(__name__, {"TrackConfig": "track.run", "TrackJob": "track.run", "track_play": "track.run",
                                      "TrackError": "track.run", "METHODS": "track.run",
                                      "MarksError": "track.marks", "load_marks": "track.marks",
                                      "PropagateConfig": "track.propagate"})
