"""Glue for the Snakemake script entry points in ``scripts/``: logging and error reporting."""

from __future__ import annotations

import contextlib
import errno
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


class _LogFile(logging.FileHandler):
    """The rule's log file, UTF-8 whatever the locale; a record it cannot write (a full disk) is dropped.

    logging's default prints a "--- Logging error ---" traceback on stderr for
    each such record; the rule's one line on stderr says why it failed instead.
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, mode="a", encoding="utf-8")

    def handleError(self, record: logging.LogRecord) -> None:  # noqa: N802 (logging's name)
        """Drop the record (see the class)."""

    def flush(self) -> None:
        """Flush what the disk takes (a full one raises here, from the buffer of earlier records)."""
        with contextlib.suppress(OSError):
            super().flush()

    def close(self) -> None:
        """Close the file; a buffer a full disk cannot take is dropped, not raised over the rule's own error."""
        with contextlib.suppress(OSError):
            super().close()


def failure_line(exc: BaseException, log_path: str | Path | None = None) -> str:
    """The one line a rule's failure ends with: the error's message; for an ``OSError`` what failed and where.

    An ``OSError`` from a plain ``write`` (a full disk) names no file, and
    ``[Errno 28] No space left on device`` alone does not say which disk: the
    line names the error (``ENOSPC``) and the file, or else the folder the
    rule writes (its log's folder's parent: the run or study folder).

    Parameters
    ----------
    exc : BaseException
        What ended the rule.
    log_path : str or Path, optional
        The rule's log (``<folder>/logs/<rule>.log``).

    Returns
    -------
    str
        One line.
    """
    if not isinstance(exc, OSError) or exc.strerror is None:
        return one_line(exc)
    code = errno.errorcode.get(exc.errno, str(exc.errno)) if exc.errno is not None else "OSError"
    where = exc.filename if exc.filename is not None else \
        (f"writing in {Path(log_path).parent.parent}" if log_path is not None else None)
    return one_line(f"{exc.strerror} ({code}{', ' + str(where) if where is not None else ''})")


@contextlib.contextmanager
def logged(log_path: str | Path, name: str) -> Iterator[logging.Logger]:
    """Log to ``log_path``; on an exception, log its traceback and leave one line on stderr.

    The rule fails (and Snakemake removes its outputs): with exit status 1 and
    no traceback for an :data:`EXPECTED` refusal, else with the exception re-raised.
    The log starts with a ``started`` record, so that the file holds a block of
    its own before the rule writes anything else: on a disk that the rule then
    fills (ENOSPC) the one-line ERROR record still fits in it (no traceback is
    logged for a full disk), and status.csv can quote it.
    """
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    logger = logging.getLogger(f"shearcell.{name}")
    logger.setLevel(logging.INFO)
    handler = _LogFile(log_path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logger.addHandler(handler)
    try:
        logger.info("%s started", name)
        yield logger
    except Exception as exc:
        line = failure_line(exc, log_path)
        full = isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
        if not full:  # a full disk's traceback says nothing more, and would not fit
            logger.error("%s", traceback.format_exc())
        if isinstance(exc, OSError):  # the traceback's last line names no file: status.csv quotes this one
            logger.error("%s: %s", exc.__class__.__name__, line)
        sys.stderr.write(f"shearcell {name}: {line}\n")
        if isinstance(exc, EXPECTED):
            raise SystemExit(1) from None
        raise
    finally:
        logger.removeHandler(handler)
        handler.close()
