"""The analysis of one run: snapshots -> radial bins, time series, summary.

::

    base      SnapshotAnalysis (prepare / one snapshot / conclude), Reducer
    snapshot  Snapshot: a frame with its force moments and wall torques
    reducers  per-snapshot accumulations: Lätzel bin sums, domain series, stability
    circle    CircleTorque: the exact torque through circles (method of planes), per snapshot
    fields    formulas from bin sums to stresses, velocities, rates
    torque    the torque profile's balance
    run       RunAnalysis: the run's bin table, time series and summary
    summary   RunSummary, the typed summary.json
"""

from .base import NotComputedError, Reducer, SnapshotAnalysis
from .circle import CircleTorque
from .run import BIN_COLUMNS, BIN_VALUE_COLUMNS, TIMESERIES_COLUMNS, RunAnalysis, analyse
from .snapshot import SNAPSHOT_COLUMNS, Snapshot, snapshot_table
from .summary import RunSummary

__all__ = ["BIN_COLUMNS", "BIN_VALUE_COLUMNS", "CircleTorque", "NotComputedError", "Reducer", "RunAnalysis",
           "RunSummary", "SNAPSHOT_COLUMNS", "Snapshot", "SnapshotAnalysis", "TIMESERIES_COLUMNS", "analyse",
           "snapshot_table"]
