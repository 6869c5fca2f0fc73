"""The policy's settings (light: no torch; the values live in :mod:`grounding.config`)."""

from grounding.config import DEFAULT_VIEWS, PolicyConfig

__all__ = ["DEFAULT_VIEWS", "PolicyConfig"]
