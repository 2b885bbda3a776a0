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

#: How the reason of a run whose servo wall (pressure control) reached its limit begins, on either engine.
SERVO_LIMIT = "the servo wall grew to the largest outer radius, inner_radius + 2 gap"
#: The smallest ``Scene.speed_ratio`` measured to end so (25.4 on the test cell; 20.3 held): docs/rheology.md.
GAS_SPEED_RATIO = 25.0


def servo_reason(line: str) -> str:
    """The reason of a run stopped by its servo wall's limit (the runner adds the speed ratio)."""
    return (f"{SERVO_LIMIT}: the flow's pressure there still exceeds the target (raise pressure or gap, or "
            f"lower omega): {line}")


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
