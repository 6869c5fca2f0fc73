"""Feature extractors behind one interface: ``embedded`` (default, offline) and ``siglip2:PATH``."""

from __future__ import annotations

from symbolize.features.base import Block, FeatureExtractor, bboxes, square_crop
from symbolize.features.embedded import EmbeddedFeatures
from symbolize.tracks import SymbolizeError


def get_extractor(spec: str) -> FeatureExtractor:
    """``embedded`` (= ``embedded:loads-only``; ``embedded:support-only`` leaves every other tracked
    object but an object's support out of its surroundings) or ``siglip2:PATH`` (a local
    transformers checkpoint directory)."""
    name, _, arg = spec.partition(":")
    if name == "embedded" and arg in ("", "loads-only", "support-only"):
        return EmbeddedFeatures(loads_only=arg != "support-only")
    if name in ("siglip2", "siglip"):
        if not arg:
            raise SymbolizeError(f"--features {name} needs a checkpoint directory: --features {name}:PATH")
        from symbolize.features.siglip import SiglipFeatures

        return SiglipFeatures(arg)
    raise SymbolizeError(f"unknown feature extractor {spec!r}; use embedded, embedded:support-only or siglip2:PATH")


__all__ = ["Block", "EmbeddedFeatures", "FeatureExtractor", "bboxes", "get_extractor", "square_crop"]
