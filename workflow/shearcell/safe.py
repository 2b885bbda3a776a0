"""What may enter a deck: finite numbers, formatted here, and names checked against a strict pattern.

A deck is a program (LAMMPS has a ``shell`` command), so nothing from the
config reaches it unchecked. :mod:`shearcell.decks` and the engine adapters
format every template value through these functions.
"""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

from .errors import ShearcellError

_IDENT = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")  # used with fullmatch: no trailing newline


class DeckError(ShearcellError):
    """A value that cannot be rendered safely into a deck."""


def number(value: Any, key: str) -> str:
    """Format a finite real number for a deck, or raise :class:`DeckError` naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise DeckError(f"deck value {key}: {value!r} is not a number; allowed: finite real numbers")
    if not math.isfinite(float(value)):
        raise DeckError(f"deck value {key}: {value!r} is not finite; allowed: finite real numbers")
    if isinstance(value, numbers.Integral):
        return str(int(value))
    return f"{float(value):.12g}"


def identifier(value: Any, key: str) -> str:
    """Check a name for a deck comment: letters, digits, '.', '_' and '-' only."""
    if not isinstance(value, str) or not _IDENT.fullmatch(value):
        raise DeckError(f"deck value {key}: {value!r} is not allowed; allowed: names matching {_IDENT.pattern}")
    return value


def choice(value: Any, key: str, allowed: tuple[str, ...]) -> str:
    """Check an enum value against ``allowed``."""
    if value not in allowed:
        raise DeckError(f"deck value {key}: {value!r} is not allowed; allowed: one of {', '.join(allowed)}")
    return value
