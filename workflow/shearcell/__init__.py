"""shearcell: stresses in a granular Couette shear cell with real DEM engines.

The data path, one room per stage (docs/architecture.md)::

    config -> scene -> packing -> decks -> engines (adapters, runner, readers)
           -> runs.load_run -> analysis (snapshots -> bins, time series, summary)
           -> study (tables, status, curves, trade-off) -> plots
"""

from ._version import __version__


def load_run(run_dir, analysis=None):
    """Open a finished run directory; see :func:`shearcell.runs.load_run`."""
    from .runs import load_run as _load_run

    return _load_run(run_dir, analysis)


__all__ = ["__version__", "load_run"]
