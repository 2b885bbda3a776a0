"""shearcell: stresses in a granular Couette shear cell with real DEM engines.

The data path, one module per stage::

    config -> scene -> packing -> decks -> engines (run, dumps) -> runs.load_run
           -> stress (force moments) -> binning (weights) -> tables (bins, time series)
           -> plots
"""

__version__ = "0.4.1"


def load_run(run_dir, analysis=None):
    """Open a finished run directory; see :func:`shearcell.runs.load_run`."""
    from .runs import load_run as _load_run

    return _load_run(run_dir, analysis)


__all__ = ["__version__", "load_run"]
