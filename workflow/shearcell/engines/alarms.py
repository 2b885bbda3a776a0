"""Numerical trouble an engine reports while it runs: its error lines and its thermo output.

A run that ends on one of these is ``unstable``, not failed: it is marked and
left out of averages, and the rest of the study goes on. Adapters add their
own alarms (:meth:`shearcell.engines.base.Engine.numerical_reason`); the
snapshots' checks are :mod:`shearcell.stability`.
"""

from __future__ import annotations

import math
import re

#: Engine errors that mean the integration went bad rather than a broken deck.
NUMERICAL_ERRORS = re.compile(r"Lost atoms|Out of range atoms|Neighbor list overflow|"
                              r"Too many neighbor bins|Non-numeric|[Nn]a[Nn]\b|inf\b")


def engine_reason(errors: list[str]) -> str | None:
    """The engine error line that marks numerical trouble, or None (adapters add their own alarms)."""
    for line in errors:
        if line.startswith("ERROR") and NUMERICAL_ERRORS.search(line):
            return line
    return None


def thermo_reason(log_text: str) -> str | None:
    """A thermo line with a non-finite value, or None."""
    for line in log_text.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0].isdigit():
            for p in parts[1:3]:
                try:
                    if not math.isfinite(float(p)):
                        return f"non-finite thermo output at step {parts[0]}: {line.strip()}"
                except ValueError:
                    break
    return None
