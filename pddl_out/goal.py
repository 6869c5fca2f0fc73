"""The goal language: ``bowl=s2 & stove=s1`` or, with aliases, ``bowl is on_stove and stove is on``.

The grammar is ``goal.lark``.  Values may be state ids (``s2``) or aliases from
``symbols/aliases.toml`` with either ``=`` or ``is``.  Every error names the column, the offending
token and what would have been valid.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

from lark import Lark, Transformer, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from sim.names import short


class GoalError(ValueError):
    """A goal (or state) expression that cannot be used; one line, with the column."""


_PARSER = Lark(resources.files("pddl_out").joinpath("goal.lark").read_text(), parser="lalr",
               propagate_positions=True, maybe_placeholders=False)


@dataclass(frozen=True)
class Atom:
    obj: str
    value: str
    column: int  # 1-based column of the object name
    value_column: int


class _Atoms(Transformer):
    def conj(self, atoms):
        return list(atoms)

    def _atom(self, items):
        obj, val = items
        return Atom(str(obj), str(val), obj.column, val.column)

    eq = _atom
    is_ = _atom


def parse_atoms(text: str, what: str = "goal") -> list[Atom]:
    """Syntax only: the atoms of ``text``, in order; ``what`` names it in errors (goal, initial state)."""
    if not text or not text.strip():
        raise GoalError(f"empty {what}; write object=state pairs joined by &, e.g. bowl=s2 & stove=s1")
    shown = short(text)
    try:
        tree = _PARSER.parse(text)
    except UnexpectedEOF:
        raise GoalError(f"malformed {what} {shown}: it ends early at column {len(text) + 1}; "
                        "write object=state pairs joined by &") from None
    except UnexpectedToken as e:
        tok = e.token
        if tok.type == "$END":
            raise GoalError(f"malformed {what} {shown}: it ends early at column {len(text) + 1}; "
                            "write object=state pairs joined by &") from None
        raise GoalError(f"malformed {what} {shown} at column {tok.column}: unexpected {short(str(tok), 40)}; "
                        f"write object=state pairs joined by &") from None
    except UnexpectedCharacters as e:
        raise GoalError(f"malformed {what} {shown} at column {e.column}: unexpected {text[e.pos_in_stream]!r}; "
                        "names are letters, digits, _ and -") from None
    except UnexpectedInput as e:  # pragma: no cover - other lark errors
        raise GoalError(f"malformed {what} {shown} at column {getattr(e, 'column', '?')}") from None
    atoms = _Atoms().transform(tree)
    return atoms if isinstance(atoms, list) else [atoms]


def resolve(text: str, states: dict[str, list[str]], aliases: dict[str, dict[str, str]] | None = None,
            what: str = "goal") -> dict[str, str]:
    """Parse ``text`` into ``{object: state id}`` against the known objects, states and aliases."""
    aliases = aliases or {}
    out: dict[str, str] = {}
    where: dict[str, Atom] = {}
    for a in parse_atoms(text, what):
        if a.obj not in states:
            raise GoalError(f"{what} {short(text)} at column {a.column}: unknown object {short(a.obj, 40)}; "
                            f"objects are {', '.join(states)}")
        by_alias = {alias: s for s, alias in aliases.get(a.obj, {}).items()}
        if a.value in states[a.obj]:
            s = a.value
        elif a.value in by_alias and by_alias[a.value] in states[a.obj]:
            s = by_alias[a.value]
        else:
            valid = [f"{s} ({aliases[a.obj][s]})" if s in aliases.get(a.obj, {}) else s for s in states[a.obj]]
            raise GoalError(f"{what} {short(text)} at column {a.value_column}: {a.obj} has no state {short(a.value, 40)}; "
                            f"its states are {', '.join(valid)}")
        if a.obj in out and out[a.obj] != s:
            first = where[a.obj]
            raise GoalError(f"{what} {short(text)} contradicts itself: {a.obj} cannot be both {first.value} "
                            f"(column {first.column}) and {a.value} (column {a.column})")
        out[a.obj] = s
        where[a.obj] = a
    return out


def describe(assignment: dict[str, str], aliases: dict[str, dict[str, str]] | None = None) -> str:
    """``bowl=s2 (on_stove) & stove=s1`` for messages."""
    aliases = aliases or {}
    parts = []
    for o, s in assignment.items():
        a = aliases.get(o, {}).get(s)
        parts.append(f"{o}={s}" + (f" ({a})" if a else ""))
    return " & ".join(parts)


#: the name the package exports (``pddl_out.parse_goal``)
parse_goal = resolve
