"""Idle cores as MPI ranks: a simulation that finds fewer simulations running than its invocation has
cores takes a share of the idle ones, at its start and again at each segment of an adaptive run.

Snakemake gives each ``simulate`` job one core (its ``tasks``). Where a study has
fewer runs left than ``--cores`` (a one-run study, or the last run of a study),
cores sit idle while a run could use them: 2 MPI ranks run the standard cell
1.3x (LAMMPS) to 1.6x (LIGGGHTS) as fast as one on an idle machine
(docs/benchmarks.md#mpi). Snakemake cannot give a running
job more cores, so the runs arrange it among themselves: each simulation of a
local invocation keeps a note in its run folder (:data:`NOTE`: its process id
and its ranks now), and before each segment it counts the live notes in the
results folder and takes ``cores // live`` ranks, never more than the cores the
others leave, nor fewer than one rank per :data:`MIN_PARTICLES_PER_RANK`
particles (below that, MPI's exchanges cost more than the second core gives).

A simulation takes fewer ranks at once and more only when two looks in a row
find room (:meth:`Share.ranks`): a core is idle for a moment between one run's
end and the next job's start, which a single look would take for room. A run
that grew anyway while another job started shares the cores with it until its
next segment. Restart files do not depend on the ranks, so a segment can
resume on another count; the trajectory does (the forces are summed in another
order), so run.json records each segment's ranks, and the share is off unless
the config says ``idle_cores: true``: which segments find room depends on when
the other runs end, so a rerun would not repeat the run (on the default study's
α = 0.81 run a few segments on 2 ranks led to another long-lived state,
docs/running.md#idle-cores).

Off also where the user chose the ranks (``tasks`` above 1), in a job that
Slurm started (it has an allocation of its own), and outside a Snakemake
invocation that set :data:`ENV`.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .. import atomic

#: Environment variable by which the invocation (workflow/rules/common.smk) tells its jobs its cores.
ENV = "SHEARCELL_CORES"
#: ... and the Slurm job it runs in, if any: a job with another one runs in an allocation of its own.
ENV_JOB = "SHEARCELL_CORES_SLURM_JOB"
#: The note a sharing simulation keeps in its run folder while it runs.
NOTE = ".simulating"
#: Fewest particles per rank (the standard cell, 1704 grains, gains 1.33x on 2 LAMMPS ranks, the smoke cell,
#: 288, loses: 0.87x; bench/mpi_speedup.py).
MIN_PARTICLES_PER_RANK = 600
#: Seconds between the two looks for room before a simulation's first segment.
SETTLE_S = 5.0
#: The launcher a shared core is started with (the engine's adapter resolves it to its own MPI's).
LAUNCHER = "mpiexec"


def fair_ranks(cores: int, others: Iterable[int], n_atoms: int,
               min_particles: int = MIN_PARTICLES_PER_RANK) -> int:
    """The ranks a simulation takes beside live simulations on ``others`` ranks each.

    Its fair share ``cores // (1 + len(others))``, at most the cores the others
    leave, at most ``n_atoms // min_particles``, and at least 1.

    >>> fair_ranks(2, [], 1704), fair_ranks(2, [1], 1704), fair_ranks(4, [1], 1704), fair_ranks(2, [], 300)
    (2, 1, 2, 1)
    """
    others = list(others)
    share = min(cores // (1 + len(others)), cores - sum(others), n_atoms // max(min_particles, 1))
    return max(1, share)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


@dataclass
class Share:
    """The idle-core share of one simulation in ``run_dir`` of a results folder with ``cores`` cores."""

    run_dir: Path
    cores: int
    n_atoms: int
    min_particles: int = MIN_PARTICLES_PER_RANK
    #: seconds between the two looks before the first segment
    settle_s: float = SETTLE_S
    #: (first step, ranks) of each segment started so far
    segments: list[tuple[int, int]] = field(default_factory=list)
    _room_before: bool = field(default=False, repr=False)

    @classmethod
    def for_job(cls, run_dir: Path, n_atoms: int, *, enabled: bool, mpi: str, tasks: int) -> "Share | None":
        """The share of a ``simulate`` job, or None where it runs on the ranks it was given (module doc)."""
        cores = os.environ.get(ENV, "")
        own_allocation = os.environ.get("SLURM_JOB_ID", "") != os.environ.get(ENV_JOB, "")
        if not enabled or mpi or tasks > 1 or own_allocation or not cores.isdigit() or int(cores) < 2:
            return None
        return cls(Path(run_dir), int(cores), n_atoms)

    @property
    def note(self) -> Path:
        return self.run_dir / NOTE

    def _others(self) -> list[int]:
        """The ranks of the other live simulations of the results folder (``<results>/<study>/<run>/NOTE``)."""
        ranks = []
        for path in self.run_dir.parent.parent.glob(f"*/*/{NOTE}"):
            if path == self.note:
                continue
            try:
                note = json.loads(path.read_text(encoding="utf-8"))
                pid, n = int(note["pid"]), int(note["ranks"])
            except (OSError, ValueError, KeyError, TypeError):
                continue  # being written, or gone
            if _alive(pid):
                ranks.append(n)
        return ranks

    def _write(self, ranks: int) -> None:
        atomic.write_text(self.note, json.dumps({"pid": os.getpid(), "ranks": ranks}))

    def _room(self) -> int:
        return fair_ranks(self.cores, self._others(), self.n_atoms, self.min_particles)

    def ranks(self) -> int:
        """The ranks for the next segment, noted in the run folder for the others.

        Fewer at once; more only on the second look in a row that finds room
        (at the first segment, two looks :attr:`settle_s` apart): a core is
        idle for a moment between one run's end and the next job's start (its
        analysis, the next run's simulation), and simulations that start
        together write their notes a moment apart.
        """
        current = self.segments[-1][1] if self.segments else 1
        self._write(current)  # counted by a simulation deciding at the same moment
        room = self._room()
        if not self.segments and room > current:
            time.sleep(self.settle_s)
            room = min(room, self._room())
            grow = True
        else:
            grow = self._room_before
        self._room_before = room > current
        ranks = room if room <= current or grow else current
        self._write(ranks)
        return ranks

    def launch(self, step: int) -> tuple[str, int]:
        """The ``(mpi, tasks)`` of the segment that starts at ``step``: the launcher with more than one
        rank, else serial; recorded in :attr:`segments`."""
        ranks = self.ranks()
        self.segments.append((step, ranks))
        return (LAUNCHER, ranks) if ranks > 1 else ("", 1)

    def end(self) -> None:
        """Remove the note (the run is over)."""
        self.note.unlink(missing_ok=True)
