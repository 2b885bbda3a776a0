"""A finished run directory as Python objects: ``load_run(run_dir)``.

Layout of a run directory (written by the workflow)::

    scene.json      parameters, derived values (time step, ...), hash, packing
    deck.lmp        the rendered deck;  atoms.data  the initial packing
    log.lammps      engine log;  run.json  engine version, timings, commit
    atoms.dump      per-atom snapshots;  contacts.dump  pair contacts
    ring_torque.dat ring torques, mean over each snapshot interval (~one sample per collision)
    bins.csv        radial bin table;  timeseries.csv  domain averages per snapshot
    summary.json    analysis parameters, steady-state start, torque balance, spikes
    shared.json     only in a run that reuses an identical run's simulation:
                    {"source": "<study>/<run>"}; dumps, log and run.json are read there
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import layout
from .config import scene_defaults
from .engines import Frame, read_ring_torques
from .engines import frames as read_frames
from .scene import ANALYSIS_KEYS, Scene

def simulation_path(run_dir: str | Path) -> Path:
    """Where a run directory's simulation lives: itself, or the source named in its shared.json."""
    run_dir = Path(run_dir)
    shared = run_dir / layout.SHARED
    if shared.exists():
        return run_dir.parent.parent / json.loads(shared.read_text())["source"]
    return run_dir


class Run:
    """One run directory.

    Attributes
    ----------
    path : Path
        The run directory.
    scene : Scene
        The scene the run was rendered from.
    """

    def __init__(self, path: str | Path, analysis: dict[str, Any] | None = None):
        self.path = Path(path)
        scene_file = self.path / layout.SCENE
        if not scene_file.exists():
            raise FileNotFoundError(f"{self.path} is not a shearcell run directory (no scene.json)")
        self.record: dict[str, Any] = json.loads(scene_file.read_text())
        defaults = scene_defaults()
        if analysis is None:
            summary = self.path / layout.SUMMARY
            analysis = json.loads(summary.read_text())["analysis"] if summary.exists() else {}
        # analysis keys added after a run was analysed take their defaults
        analysis = {**{k: defaults[k] for k in ANALYSIS_KEYS}, **analysis}
        self.scene = Scene.from_json(self.record, analysis)
        #: Folder holding the simulation (dumps, engine log, run.json): the run's
        #: own, or that of the identical run it shares (shared.json).
        self.data_path = simulation_path(self.path)

    @cached_property
    def meta(self) -> dict[str, Any]:
        """Engine metadata from ``run.json`` (version, wall time, atom-steps/s, ...)."""
        return json.loads((self.data_path / layout.META).read_text())

    def frames(self) -> Iterator[Frame]:
        """Snapshots in the engine-independent :class:`~shearcell.engines.Frame` format.

        Only every ``snapshot_stride``-th snapshot up to ``average_until`` (analysis keys).
        """
        stride, until = self.scene.snapshot_stride, self.scene.average_until
        for k, frame in enumerate(read_frames(self.scene, self.data_path)):
            if until is not None and frame.time > until * (1 + 1e-9):
                return
            if k % stride == 0:
                yield frame

    def ring_torques(self, times: np.ndarray) -> pd.DataFrame | None:
        """Mean ring torques over the interval up to each analysed snapshot (``ring_torque.dat``).

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s] (those :meth:`frames` yields), increasing.

        Returns
        -------
        pandas.DataFrame or None
            One row per snapshot: ``torque_inner, torque_outer, torque_base`` [N m],
            the z torque of each ring (and of floor and lid) on the particles
            averaged over the table's rows after the previous snapshot up to this one
            (NaN for the first); None for a run without ``ring_torque.dat``
            (decks before shearcell 0.3.0, or without stress output).
        """
        table = read_ring_torques(self.data_path / layout.TORQUE, self.scene.timestep)
        if table is None:
            return None
        times = np.asarray(times, float)
        t = table["time"].to_numpy()
        tol = 1e-6 * self.scene.timestep
        # row k of the table belongs to the first snapshot at or after it
        slot = np.searchsorted(times + tol, t, side="left")
        keep = (slot > 0) & (slot < times.size)
        out = {}
        for col in ("torque_inner", "torque_outer", "torque_base"):
            total = np.bincount(slot[keep], table[col].to_numpy()[keep], minlength=times.size)
            count = np.bincount(slot[keep], minlength=times.size)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[col] = np.where(count > 0, total / count, np.nan)
        return pd.DataFrame(out)

    def snapshots(self, route: str = "auto") -> Iterator[tuple[float, pd.DataFrame]]:
        """Yield ``(time [s], DataFrame)`` per snapshot.

        The frame has the columns ``id, radius [m], x, y [m], vx, vy [m/s],
        omega [rad/s], mxx, mxy, myx, myy`` — the force moment
        ``M^p_ab = sum_c f_a l_b`` over pair and ring contacts [N m], by the
        ``route`` of :func:`shearcell.analysis.snapshot.snapshot_table` — plus ``type``, ``mass`` and, where
        dumped, the engine's pair stress x area ``sxx, syy, sxy`` and torque ``tqz`` [N m].
        """
        from .analysis.snapshot import snapshot_table  # analysis builds on runs, not the reverse

        for frame in self.frames():
            yield frame.time, snapshot_table(frame, route)

    @cached_property
    def bins(self) -> pd.DataFrame:
        """The radial bin table ``bins.csv`` (columns: :data:`shearcell.columns.BINS`)."""
        return pd.read_csv(self.path / layout.BINS)

    @cached_property
    def timeseries(self) -> pd.DataFrame:
        """Domain averages per snapshot ``timeseries.csv``."""
        return pd.read_csv(self.path / layout.TIMESERIES)

    @cached_property
    def summary(self) -> dict[str, Any]:
        """Per-run figures ``summary.json``: steady state, torque balance, spikes, shear band."""
        return json.loads((self.path / layout.SUMMARY).read_text())


def load_run(run_dir: str | Path, analysis: dict[str, Any] | None = None) -> Run:
    """Open a run directory written by the workflow.

    ``analysis`` overrides the analysis parameters (``n_bins``, ``weights``,
    ``transient``, ``transient_method``, ``thickness``); by default they are
    those recorded in ``summary.json``.

    Examples
    --------
    >>> run = load_run("results/smoke/alpha0.8")          # doctest: +SKIP
    >>> for t, df in run.snapshots():                     # doctest: +SKIP
    ...     print(t, df[["mxx", "myy"]].sum().values)
    >>> run.bins[["x_over_d", "sigma_T", "deviatoric_fraction"]]  # doctest: +SKIP
    """
    return Run(run_dir, analysis)
