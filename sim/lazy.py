"""Lazy package exports (PEP 562): a package's public names are imported when first used.

``import sim.playdata`` or ``from symbolize.config import SymbolizeConfig`` then load only what
they need, not MuJoCo, torch or scikit-learn, so ``vis2plan --help`` and a one-line error for a
mistyped path start in a fraction of a second.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict[str, str]):
    """``__getattr__`` for ``package`` that imports ``exports[name]`` (a module) on first use."""

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(importlib.import_module(package), name, value)
        return value

    return __getattr__


def resolve(where):
    """A registry entry: ``"module:attribute"`` is imported on use; anything else is itself.

    Registries hold strings so that listing their names (for ``--help``) imports nothing heavy."""
    if not isinstance(where, str):
        return where
    module, attr = where.split(":")
    return getattr(importlib.import_module(module), attr)
