"""A finished run directory as Python objects: ``load_run(run_dir)``.

:class:`Run` is the facade over one run directory: its records, read and
checked by :mod:`shearcell.rundir` (scene.json, run.json, summary.json,
shared.json, the analysis tables), and the engine's outputs, read by
:mod:`shearcell.engines` (the dumps as frames, :class:`~shearcell.engines.Frame`;
the sampled tables), checked here against the run's plan (its frames' steps, the
end run.json says it reached, the scene's chunks and control). The layout of a
run directory is described in :mod:`shearcell.rundir`.

Every file is checked as it is read: a missing, damaged or inconsistent one
raises one :class:`~shearcell.errors.RunDirError` (or, for the engine's outputs,
:class:`~shearcell.errors.DumpError`), both :class:`~shearcell.errors.ShearcellError`
and so ``ValueError``, whose message is one line naming the file and what is wrong.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import columns, layout, rundir
from .config import check_analysis, scene_defaults
from .engines import (ChunkProfiles, ChunkTable, CircleSums, Frame, interval_means, read_atom_profiles,
                      read_circle_sums, read_profiles,
                      read_ring_torques, resume)
from .engines import frames as read_frames
from .errors import DumpError, RunDirError
from .scene import ANALYSIS_KEYS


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
            raise RunDirError(f"{scene_file}: missing; {self.path} is not a shearcell run directory")
        self.record: rundir.SceneRecord = rundir.read_scene(scene_file)
        defaults = scene_defaults()
        if analysis is not None:
            check_analysis(analysis)  # the config's own limits, one line naming the key
        if analysis is None:
            analysis = self.summary["analysis"] if (self.path / layout.SUMMARY).exists() else {}
        # analysis keys added after a run was analysed take their defaults
        analysis = {**{k: defaults[k] for k in ANALYSIS_KEYS}, **analysis}
        self.scene = rundir.scene_of(scene_file, self.record, analysis)
        #: Folder holding the simulation (dumps, engine log, run.json): the run's
        #: own, or that of the identical run it shares (shared.json).
        self.data_path = rundir.simulation_path(self.path)
        if self.data_path != self.path:
            # the shared simulation must be of this very scene (what share_run checked when it wrote shared.json)
            rundir.check_shared(self.path, self.data_path, self.scene.hash)
        if (self.data_path / layout.META).exists():
            self.simulated_in  # noqa: B018 (read run.json now: a damaged one is refused when the run is opened)
            # the simulation ran the inputs scene.json describes: not a run re-rendered since
            rundir.check_rendered(self.data_path, self.meta)
        if self.scene.pressure_controlled:
            radius = self._binned_radius()
            if radius is not None:
                self.scene = dataclasses.replace(self.scene, wall_radius=radius)

    def _binned_radius(self) -> float | None:
        """Under pressure control, the outer radius to bin to: the servo wall's mean over the run's second half.

        A rule that needs no analysis (the steady window depends on the
        bins): once the servo holds, its wall moves by a small fraction of a
        diameter (summary.json ``pressure_control``). None before the run has
        written any of ``ring_torque.dat``.
        """
        table = read_ring_torques(self.data_path / layout.TORQUE, self.scene.timestep)
        if table is None or table.empty or "outer_radius" not in table:
            return None
        steps = table["step"].to_numpy()
        late = steps >= 0.5 * steps[-1]
        return float(np.mean(table["outer_radius"].to_numpy()[late]))

    @cached_property
    def simulated_in(self) -> str | None:
        """``<study>/<run>`` whose simulation this run reuses (shared.json or copied files); None if its own."""
        if self.data_path != self.path:
            return f"{self.data_path.parent.name}/{self.data_path.name}"
        return rundir.simulated_in(self.data_path / layout.META, self.meta)

    @cached_property
    def meta(self) -> dict[str, Any]:
        """Engine metadata from ``run.json`` (version, wall time, atom-steps/s, ...)."""
        return rundir.read_meta(self.data_path / layout.META)

    def frames(self) -> Iterator[Frame]:
        """Snapshots in the engine-independent :class:`~shearcell.engines.Frame` format.

        Only every ``snapshot_stride``-th snapshot up to ``average_until`` (analysis keys),
        and never a frame run.json lists in ``restart_frames``: the one a resumed
        segment writes as it starts holds ring forces and torques that an
        uninterrupted run would not have (docs/engines.md, "The restart frame");
        in an adaptive run none at a segment end (:meth:`Scene.analysed_step`).

        Raises
        ------
        DumpError
            If a dump is damaged (see :func:`shearcell.engines.dumps.read_frames`),
            or its frames are not the run's plan: one every ``sample_every``
            steps from step 0 and, when run.json says the run finished, up to
            its last step (a dump cut by whole frames).
        """
        stride, until = self.scene.snapshot_stride, self.scene.average_until
        every, dt = self.scene.sample_every, self.scene.timestep
        atoms = self.data_path / layout.ATOMS_DUMP
        step, skip = None, self._restart_frames()
        for k, frame in enumerate(read_frames(self.scene, self.data_path)):
            step = round(frame.time / dt)
            if step != k * every:
                raise DumpError(f"{atoms}: frame {k} is at step {step}; expected step {k * every} "
                                f"(one frame every {every} steps from 0: frames missing or out of place)")
            if until is not None and frame.time > until * (1 + 1e-9):
                return
            if k % stride == 0 and step not in skip and self.scene.analysed_step(step):
                yield frame
        n_steps = self._planned_steps()
        if n_steps is not None and (step is None or step < n_steps - n_steps % every):
            raise DumpError(f"{atoms}: ends at step {step}; run.json says the run finished {n_steps} steps, "
                            f"so frames up to step {n_steps - n_steps % every} were expected (the dump lost its end)")

    def _restart_frames(self) -> set[int]:
        """Steps of the frames written as a resumed segment started (run.json ``restart_frames``)."""
        if not (self.data_path / layout.META).exists():
            return set()
        return rundir.restart_frames(self.data_path / layout.META, self.meta)

    def _planned_steps(self) -> int | None:
        """The steps of a run that run.json says finished ok (None: no run.json, or not ok)."""
        if not (self.data_path / layout.META).exists() or self.meta["status"] != "ok":
            return None
        n = self.meta.get("n_steps", self.scene.n_steps)
        return n if isinstance(n, int) and not isinstance(n, bool) else self.scene.n_steps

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
            (NaN for the first), and under pressure control the servo wall's
            ``outer_radius`` [m] and ``wall_pressure`` [Pa] averaged alike; None for
            a run without ``ring_torque.dat`` (decks before shearcell 0.3.0, or
            without stress output).
        """
        path = self.data_path / layout.TORQUE
        table = read_ring_torques(path, self.scene.timestep)
        if table is None:
            return None
        times = np.asarray(times, float)
        if table.empty and self._planned_steps() is not None:
            # an empty table is what an unstable run leaves; after a good run it is damage
            raise DumpError(f"{path}: empty, but run.json says the run finished ok; "
                            "expected one row per snapshot interval")
        servo = [c for c in columns.names(columns.TIMESERIES_SERVO) if c in table]  # pressure control
        if bool(servo) != self.scene.pressure_controlled and not table.empty:
            raise DumpError(f"{path}: {'has' if servo else 'lacks'} the servo wall's columns (radius, pressure), "
                            f"but the run is under control {self.scene.control}; expected "
                            f"{'5' if self.scene.pressure_controlled else '3 or 4'} columns")
        cols = ["torque_inner", "torque_outer", "torque_base"] + servo
        means = self._interval_means(path, "rows", times, table["step"].to_numpy(), table[cols].to_numpy())
        return pd.DataFrame(means, columns=cols)

    def _interval_means(self, path: Path, what: str, times: np.ndarray, steps: np.ndarray,
                        values: np.ndarray) -> np.ndarray:
        """:func:`~shearcell.engines.interval_means` of a table of this run, which must reach its last snapshot.

        Raises
        ------
        DumpError
            If the table ends before the last snapshot.
        """
        self._reaches(path, what, times, steps)
        return interval_means(times, steps, values, self.scene.timestep)

    def _reaches(self, path: Path, what: str, times: np.ndarray, steps: np.ndarray) -> None:
        """:class:`DumpError` if a table of this run ends before its last snapshot (``times``)."""
        tol = 1e-6 * self.scene.timestep
        t = np.asarray(steps) * self.scene.timestep
        if times.size and t.size and t[-1] < times[-1] - tol:
            raise DumpError(f"{path}: ends at step {steps[-1]}, before the last snapshot at step "
                            f"{round(times[-1] / self.scene.timestep)}; expected {what} up to the last snapshot")


    def circle_sums(self, times: np.ndarray) -> tuple[CircleSums, np.ndarray] | None:
        """Chunk sums of the particles' torques about the axis over the interval up to each snapshot.

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s], increasing.

        Returns
        -------
        tuple or None
            The table (``circle_torque.dat``, :class:`~shearcell.engines.CircleSums`)
            and its ``tz`` averaged over the rows after the previous analysed
            snapshot up to each one, ``(n_snapshots, n_chunks)`` (NaN for the first);
            None where the run's deck does not write the file (LIGGGHTS, decks of
            shearcell 0.4.1 and earlier).
        """
        got = self._chunk_table(layout.CIRCLE, read_circle_sums, "the chunk sums of the run")
        if got is None:
            return None
        path, table = got
        return table, self._interval_means(path, "blocks", np.asarray(times, float), table.steps, table.tz)

    def profiles(self, times: np.ndarray) -> tuple[ChunkProfiles, dict[str, np.ndarray]] | None:
        """The engine's time-averaged chunk profiles over the interval up to each snapshot.

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s], increasing.

        Returns
        -------
        tuple or None
            The table (``profiles.dat``, :class:`~shearcell.engines.ChunkProfiles`)
            and, per value (and ``count``), its means over the rows after the
            previous analysed snapshot up to each one, ``(n_snapshots, n_chunks)``
            (NaN for the first); None where the run's deck writes neither that
            file nor the profiles per particle (``profile_atoms.dump``, LIGGGHTS,
            put into the chunks here: :func:`~shearcell.engines.read_atom_profiles`):
            the monolayer mode, decks rendered before these existed.
        """
        if self.profiles_source == layout.PROFILE_ATOMS:
            n_chunks = self.scene.circle_chunks
            got = self._chunk_table(layout.PROFILE_ATOMS, lambda p, lo, w: read_atom_profiles(p, lo, w, n_chunks),
                                    "the run's radial profiles per particle")
        else:
            got = self._chunk_table(layout.PROFILES, read_profiles, "the run's radial profiles")
        if got is None:
            return None
        path, table = got
        times = np.asarray(times, float)
        self._reaches(path, "blocks", times, table.steps)
        return table, table.interval_means(times, self.scene.timestep)

    @property
    def profiles_source(self) -> str | None:
        """The file the engine's time-averaged profiles come from: ``profiles.dat`` (chunks, LAMMPS),
        ``profile_atoms.dump`` (per particle, LIGGGHTS), or None where the deck writes neither."""
        written = resume.written_by(self.data_path, layout.DECK)
        return next((name for name in (layout.PROFILES, layout.PROFILE_ATOMS) if name in written), None)

    def _chunk_table(self, name: str, reader: Callable[[Path, float, float], ChunkTable], what: str
                     ) -> tuple[Path, ChunkTable] | None:
        """A chunk table of this run (``circle_torque.dat``, ``profiles.dat``), read and checked; None if not written.

        Raises
        ------
        DumpError
            If the deck writes the file but it is missing, holds no block after
            a run that finished ok, or its chunks are not the scene's.
        """
        if name not in resume.written_by(self.data_path, layout.DECK):
            return None
        path = self.data_path / name
        if not path.exists():
            raise DumpError(f"{path}: missing, but {layout.DECK} writes it; expected {what}")
        table = reader(path, self.scene.circle_chunk_lo, self.scene.circle_chunk_width)
        if table.steps.size == 0 and self._planned_steps() is not None:
            raise DumpError(f"{path}: no blocks, but run.json says the run finished ok; "
                            "expected one block per snapshot interval")
        if table.r_lo.size not in (0, self.scene.circle_chunks):
            raise DumpError(f"{path}: {table.r_lo.size} chunks; expected {self.scene.circle_chunks} "
                            "(circle_chunks in scene.json)")
        return path, table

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
        """The radial bin table ``bins.csv`` (columns: :data:`shearcell.columns.BINS`).

        From the engine's time-averaged profiles where the run has them
        (``summary["profiles_from"]``), else from the snapshots.

        Raises
        ------
        RunDirError
            If the table is unreadable, its columns are not exactly those of
            :data:`shearcell.columns.BINS` or a column is not numeric, or it
            does not hold one row per bin (``n_bins``, bins 0, 1, ...).
        """
        return self._bin_table(layout.BINS)

    @cached_property
    def bins_snapshots(self) -> pd.DataFrame:
        """The same bin table from the snapshots alone, ``bins_snapshots.csv``: the cross-check of :attr:`bins`.

        Raises
        ------
        RunDirError
            As :attr:`bins`.
        """
        return self._bin_table(layout.BINS_SNAPSHOTS)

    def _bin_table(self, name: str) -> pd.DataFrame:
        return rundir.read_bin_table(self.path / name, self.scene.n_bins)

    @cached_property
    def timeseries(self) -> pd.DataFrame:
        """Domain averages per snapshot ``timeseries.csv`` (columns: :data:`shearcell.columns.TIMESERIES`)."""
        return rundir.read_table(self.path / layout.TIMESERIES,
                                 columns.timeseries_names(self.scene.pressure_controlled))

    @cached_property
    def summary(self) -> dict[str, Any]:
        """Per-run figures ``summary.json``: steady state, torque balance, spikes, shear band.

        Raises
        ------
        RunDirError
            If it is not a JSON object with exactly the keys of
            :data:`shearcell.columns.SUMMARY_JSON`, a status of ok or unstable,
            analysis parameters the scene knows and a torque balance object
            (:func:`shearcell.rundir.read_summary`).
        """
        # read while the run is opened (its analysis keys), before the scene exists: the record says
        return rundir.read_summary(self.path / layout.SUMMARY, self.record["parameters"].get("control") == "pressure")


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

