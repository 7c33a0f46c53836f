"""Typed reading of TOML tables at the boundary (case.toml, recipes, profiles).

A schema says, per key, its type, whether it is required, its allowed values or range,
and its default. :func:`read_table` converts a table in one pass and collects every
problem, naming the file and the dotted key: a missing required key, a value of the
wrong type or out of range, and any key the schema does not know (with close-match
suggestions, so that ``lead_inm`` or ``[simulaton]`` are never silently dropped).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from railval.errors import suggest

REQUIRED = object()  # marker: the key has no default

# ids that become file names (sections, signals): no separators, no leading dot
SAFE_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,127}")


def safe_id(value: str) -> bool:
    """True when ``value`` can be used as a file name stem inside a folder."""
    return SAFE_ID.fullmatch(value) is not None


@dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes
    ----------
    kind
        ``str``, ``float`` (ints accepted), ``int``, ``bool``, ``list`` or ``dict``.
    default
        The value when the key is absent; :data:`REQUIRED` when it must be given.
    choices
        Allowed values (strings), if restricted.
    minimum
        Smallest allowed number, if any.
    positive
        The number must be > 0 (and finite unless ``allow_inf``).
    allow_inf
        Infinity is allowed (e.g. a straight track's radius).
    check
        Extra check: returns a problem text, or ``None``.
    """

    kind: type
    default: Any = REQUIRED
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    positive: bool = False
    allow_inf: bool = False
    check: Callable[[Any], str | None] | None = None


def unknown_key(name: str, where: str, known: list[str]) -> str:
    """``case.toml: [simulaton] is not a known table; did you mean [simulation]?``-style
    text for a key or table name the schema does not know."""
    label = f"{where}{name}"
    matches = suggest(name, known, n=1)
    hint = f"; did you mean {matches[0]!r}?" if matches else ""
    return f"{label}: unknown key{hint} (known: {', '.join(known)})"


def read_table(
    table: Any, schema: Mapping[str, Key], where: str, problems: list[str]
) -> dict[str, Any]:
    """Convert ``table`` with ``schema``; every problem goes to ``problems``.

    Parameters
    ----------
    table
        The parsed TOML table (anything else is reported).
    schema
        Key name to :class:`Key`.
    where
        Prefix naming the file and table, e.g. ``"case.toml: simulation."``.
    problems
        Collects every problem, each naming the dotted key.

    Returns
    -------
    dict
        Every schema key: the converted value, or its default (also where the given
        value was wrong, so that reading can go on and report more).
    """
    out: dict[str, Any] = {}
    if not isinstance(table, Mapping):
        problems.append(f"{where.rstrip('.')}: expected a table, got {table!r}")
        table = {}
    for name in table:
        if name not in schema:
            problems.append(unknown_key(str(name), where, list(schema)))
    for name, key in schema.items():
        if name not in table:
            if key.default is REQUIRED:
                problems.append(f"{where}{name}: missing (required)")
                out[name] = None
            else:
                out[name] = key.default
            continue
        value, problem = convert(table[name], key)
        if problem is not None:
            problems.append(f"{where}{name}: {problem}")
            value = None if key.default is REQUIRED else key.default
        out[name] = value
    return out


def convert(value: Any, key: Key) -> tuple[Any, str | None]:
    """``value`` converted to ``key.kind``, or a problem text."""
    kind = key.kind
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None, f"expected a number, got {value!r}"
        value = float(value)
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            return None, f"expected a whole number, got {value!r}"
    elif not isinstance(value, kind):
        return None, f"expected {_kind_name(kind)}, got {value!r}"
    if kind in (float, int):
        if math.isnan(value) or (math.isinf(value) and not key.allow_inf):
            return None, f"must be a finite number, got {value!r}"
        if key.positive and not value > 0:
            return None, f"must be positive, got {value!r}"
        if key.minimum is not None and value < key.minimum:
            return None, f"must be at least {key.minimum:g}, got {value!r}"
    if key.choices and value not in key.choices:
        matches = suggest(str(value), key.choices)
        hint = f"; did you mean {' or '.join(repr(m) for m in matches)}?" if matches else ""
        return None, f"must be one of {', '.join(key.choices)}, not {value!r}{hint}"
    if key.check is not None:
        problem = key.check(value)
        if problem is not None:
            return None, problem
    return value, None


def _kind_name(kind: type) -> str:
    return {str: "text", bool: "true or false", list: "a list", dict: "a table"}.get(
        kind, kind.__name__
    )
