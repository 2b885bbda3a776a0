"""The errors shearcell raises for input it refuses: one line naming the file (or key) and what is wrong.

Every one derives from :class:`ShearcellError`, itself a :class:`ValueError`,
so that callers that already catch ``ValueError`` keep working, and the
Snakemake entry points can tell an expected refusal (one line on stderr) from a
bug (a traceback). Messages read ``"<file>: <what is wrong>; <what is expected>"``.

::

    ShearcellError
    ├── ConfigError   a config value (shearcell.config)
    ├── DeckError     a value that cannot be rendered into a deck (shearcell.safe)
    ├── RunDirError   a run directory's file is missing, damaged or inconsistent (scene.json, run.json, ...)
    ├── DumpError     an engine output (atoms.dump, contacts.dump, ring_torque.dat) is not complete frames
    ├── PackingError  the initial placement cannot be made (shearcell.packing)
    ├── EngineError   the engine is missing or a run ended with an error (also a RuntimeError)
    └── RunLocked     another process simulates or renders the run directory (also a RuntimeError)
"""

from __future__ import annotations



class ShearcellError(ValueError):
    """A refused input: the message is one line naming the file or key and what is wrong."""


class RunDirError(ShearcellError):
    """A run directory's file (scene.json, run.json, summary.json, shared.json, a run table) is missing or damaged."""


class DumpError(ShearcellError):
    """An engine output (a dump or the ring-torque table) that cannot be read as complete frames."""


class PackingError(ShearcellError):
    """The initial placement of a scene cannot be made (a random placement that keeps overlaps)."""


def one_line(text: object) -> str:
    """``text`` on one line (newlines and runs of blanks become single spaces), for quoting in a message."""
    return " ".join(str(text).split())
