"""Names that come from a dataset or a user (objects, states, aliases): checked and encoded here.

Object names come from a dataset's ``segmentation_ids`` and state aliases from a user's
``aliases.toml``; both reach file names (pictures), PDDL names, messages and tables.  This module
is the one place that says which names are accepted (:func:`check_name`) and how a name becomes a
file name (:func:`file_part`); PDDL names are made unique in :class:`pddl_out.encoding.Names`.
"""

from __future__ import annotations

import unicodedata

#: longest accepted name; longer ones are almost surely a mistake (and break file systems)
MAX_LEN = 100

_SAFE = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


class BadNameError(ValueError):
    """A name that cannot be used (empty, too long, control characters); one line."""


def short(text: str, n: int = 60) -> str:
    """``repr`` of ``text`` cut to about ``n`` characters, for messages that echo user input."""
    r = repr(text)
    return r if len(r) <= n else r[: n - 5] + "...'" + f" ({len(text)} characters)"


def check_name(name, what: str = "object name") -> str:
    """``name`` if it can be used as an object or state name, else :class:`BadNameError`.

    Any printable text is accepted (dots, slashes, spaces, unicode, PDDL keywords): file and PDDL
    names are encoded from it.  Empty names, names over :data:`MAX_LEN` characters and names with
    control characters (newlines, tabs, NUL) are refused, since they cannot be shown in one line.
    """
    if not isinstance(name, str):
        raise BadNameError(f"{what} {name!r} is not text")
    if not name.strip():
        raise BadNameError(f"{what} {name!r} is empty")
    if len(name) > MAX_LEN:
        raise BadNameError(f"{what} {short(name)} is longer than {MAX_LEN} characters")
    bad = [c for c in name if unicodedata.category(c)[0] == "C"]
    if bad:
        raise BadNameError(f"{what} {short(name)} has a control character ({bad[0]!r})")
    return name


def file_part(name: str) -> str:
    """``name`` as one safe path component: letters, digits, ``_`` and ``-`` are kept, every
    other byte of its UTF-8 becomes ``%XX``.  Injective, never ``.`` or ``..``, never a separator."""
    return "".join(c if c in _SAFE else "".join(f"%{b:02X}" for b in c.encode()) for c in name)
