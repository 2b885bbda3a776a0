"""Glue for the Snakemake script entry points in ``scripts/``: logging and error reporting."""

from __future__ import annotations

import contextlib
import logging
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path

from .errors import ShearcellError, one_line

#: Refusals that carry their one-line message (engine errors and a busy run directory included),
#: and faults of the machine rather than the code (a full disk, a folder without write permission:
#: OSError): the rule fails with that line on stderr and no traceback (the traceback goes to the
#: rule's log); anything else is a bug and keeps it.
EXPECTED = (ShearcellError, OSError)


@contextlib.contextmanager
def logged(log_path: str | Path, name: str) -> Iterator[logging.Logger]:
    """Log to ``log_path``; on an exception, log its traceback and leave one line on stderr.

    The rule fails (and Snakemake removes its outputs): with exit status 1 and
    no traceback for an :data:`EXPECTED` refusal, else with the exception re-raised.
    """
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    logger = logging.getLogger(f"shearcell.{name}")
    logger.setLevel(logging.INFO)
    handler = logging.FileHandler(log_path, mode="a")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logger.addHandler(handler)
    try:
        yield logger
    except Exception as exc:
        logger.error("%s", traceback.format_exc())
        sys.stderr.write(f"shearcell {name}: {one_line(exc)}\n")
        if isinstance(exc, EXPECTED):
            raise SystemExit(1) from None
        raise
    finally:
        logger.removeHandler(handler)
        handler.close()
