"""Glue for the Snakemake script entry points in ``scripts/``: logging and error reporting."""

from __future__ import annotations

import contextlib
import logging
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def logged(log_path: str | Path, name: str) -> Iterator[logging.Logger]:
    """Log to ``log_path``; on an exception, log its traceback and leave one line on stderr.

    The exception is re-raised so that the rule fails (and Snakemake removes its outputs).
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
        sys.stderr.write(f"shearcell {name}: {exc}\n")
        raise
    finally:
        logger.removeHandler(handler)
        handler.close()
