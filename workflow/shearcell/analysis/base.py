"""The driver every run analysis shares: prepare, one snapshot at a time, conclude.

Modelled on MDAnalysis's ``AnalysisBase``: a subclass says what to set up
(:meth:`SnapshotAnalysis._prepare`), what to do with one :class:`~.snapshot.Snapshot`
(:meth:`~SnapshotAnalysis._single_snapshot`) and how to finish
(:meth:`~SnapshotAnalysis._conclude`); the loop, the snapshot selection of
the analysis keys (``snapshot_stride``, ``average_until``, in
:meth:`shearcell.runs.Run.frames`) and the progress reports live here.
Per-snapshot work that several analyses need is a :class:`Reducer`: a new
stress route or local field is a new reducer, not an edit of a long function.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from .snapshot import Snapshot

if TYPE_CHECKING:
    from ..runs import Run

#: ``progress(done, expected)`` after each snapshot (expected from the scene; may be off by one).
Progress = Callable[[int, int], None]


class NotComputedError(RuntimeError):
    """A result was asked for before :meth:`SnapshotAnalysis.run`."""


class Reducer:
    """One per-snapshot accumulation of a run analysis.

    Subclasses override :meth:`accumulate` (called once per snapshot, in time
    order) and keep what they gather as attributes the analysis reads when it
    concludes.
    """

    def accumulate(self, snapshot: Snapshot) -> None:
        """Take one snapshot."""
        raise NotImplementedError


class SnapshotAnalysis:
    """Base of the analyses of one run directory.

    Parameters
    ----------
    run : shearcell.runs.Run
        The run to analyse (its scene carries the analysis keys).
    """

    def __init__(self, run: "Run"):
        self.run_dir = run
        self.scene = run.scene
        self.n_snapshots = 0
        self._done = False

    # ---- what subclasses fill in ----------------------------------------------
    def _prepare(self) -> None:
        """Set up before the first snapshot."""

    def _single_snapshot(self, snapshot: Snapshot) -> None:
        """Take one snapshot."""
        raise NotImplementedError

    def _conclude(self) -> None:
        """Turn what was gathered into results."""

    # ---- the loop ----------------------------------------------------------------
    def expected_snapshots(self) -> int:
        """About how many snapshots the loop will see (for progress reports)."""
        s = self.scene
        end = s.time if s.average_until is None else min(s.time, s.average_until)
        n = int(round(end / (s.sample_every * s.timestep))) + 1
        return max(1, math.ceil(n / s.snapshot_stride))

    def run(self, progress: Progress | None = None) -> "SnapshotAnalysis":
        """Read every selected snapshot, then conclude; returns self."""
        self._prepare()
        expected = self.expected_snapshots()
        for frame in self.run_dir.frames():
            self._single_snapshot(Snapshot.of(frame))
            self.n_snapshots += 1
            if progress is not None:
                progress(self.n_snapshots, expected)
        self._conclude()
        self._done = True
        return self

    def _require(self, name: str) -> None:
        if not self._done:
            raise NotComputedError(f"{type(self).__name__}.{name}: call run() first")
