"""One simulation per run directory at a time: an OS file lock (``fcntl.flock``).

Two ``snakemake`` invocations from different working directories that write
the same results folder do not see each other's jobs: without a lock the
second "resumes" from the first's live restart files and both write the same
dumps and torque table. :func:`run_lock` takes an exclusive ``flock`` on
``<run_dir>/.simulate.lock`` for the whole simulation. The lock belongs to the
open file, so the kernel drops it when the process ends, however it ends
(SIGKILL included): a killed run never leaves a stale lock behind.

The default is to *stop* at once when another process holds the lock, with
one line naming the run directory and the holder (pid, host, start time,
written into the lock file): a second job that waited would hold a cluster
slot for the whole length of the first run and then redo it. ``wait=True``
waits instead (with one message line first), for interactive use.

A Snakemake invocation also holds, for as long as it runs, a second lock in
each of its run directories (:func:`claim`, ``.invocation.lock``, taken at
start-up before anything is read or removed): a second invocation (another
config, or another checkout) that asks for one of those runs stops at its
start-up with one line naming the run and the holder. Without it the second
could re-render a run between the first's steps, and the first's Snakemake
would then remove the second's files as the outputs of its own failed job.

``flock`` is local to one machine on some network file systems (Lustre without
``-o flock``, old NFS): there two hosts can both take the lock. Results
folders shared between hosts need a file system with working ``flock``.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import platform
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

from .errors import ShearcellError

#: The lock file in a run directory (hidden: not one of the run's results).
LOCK_FILE = ".simulate.lock"
#: The words of a refusal: another process holds the run (status.csv does not count it as a failure).
BUSY = "is being simulated by"
#: The lock file a Snakemake invocation holds in each of its run directories while it runs (:func:`claim`).
INVOCATION_FILE = ".invocation.lock"


class RunLocked(ShearcellError, RuntimeError):
    """Another process simulates (or renders) the same run directory."""


def _holder(path: Path) -> str:
    """Who holds the lock, as the holder wrote it into the lock file ('' if unknown)."""
    try:
        return path.read_text(encoding="utf-8").strip()
    except OSError:
        return ""


def _open_locked(path: Path, wait: bool, err: TextIO) -> int:
    """Open ``path`` and take an exclusive flock on it; the file descriptor.

    The lock file is removed when the lock is released, so a process may lock a
    file that has just been unlinked by the previous holder; it then starts
    again on the new file (the lock must be on the file the path names now).
    """
    announced = False
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                holder = _holder(path) or "another process"
                if not wait:
                    raise RunLocked(f"{path.parent} {BUSY} {holder}; wait for it to end "
                                    f"(or stop it), then run again") from None
                if not announced:
                    err.write(f"shearcell: {path.parent} is being simulated by {holder}; waiting for it\n")
                    err.flush()
                    announced = True
                fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                return fd
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)  # the previous holder removed the file: lock the current one


@contextlib.contextmanager
def run_lock(run_dir: str | Path, *, wait: bool = False, err: TextIO | None = None) -> Iterator[Path]:
    """Hold the run directory's exclusive lock for the duration of the ``with`` block.

    Parameters
    ----------
    run_dir : str or Path
        The run directory (it must exist).
    wait : bool
        Wait for another holder to finish instead of stopping.
    err : TextIO, optional
        Where the waiting message goes (stderr by default).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    RunLocked
        If another process holds the lock and ``wait`` is false: one line naming
        the run directory and the holder.
    """
    path = Path(run_dir) / LOCK_FILE
    fd = _open_locked(path, wait, err or sys.stderr)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {platform.node()} since {time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n"
                 .encode())
        yield path
    finally:
        # unlink before unlocking: a waiter on the old file then sees it gone and retries
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def claim(run_dirs: list[str | Path]) -> list[int]:
    """Take each run directory's invocation lock for as long as this process lives (creating the directory).

    The locks belong to the open files, which are not inherited by the
    invocation's jobs and which the kernel closes when the process ends,
    however it ends: nothing is released by hand and no stale lock is left.

    Parameters
    ----------
    run_dirs : list of str or Path
        The run (and study) directories of this invocation's config.

    Returns
    -------
    list of int
        The locked file descriptors (kept open until the process exits).

    Raises
    ------
    RunLocked
        If another process holds one of them: one line naming the run
        directory and the holder; the locks already taken are released.
    """
    held: list[int] = []
    try:
        for run_dir in map(Path, run_dirs):
            run_dir.mkdir(parents=True, exist_ok=True)
            path = run_dir / INVOCATION_FILE
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                holder = _holder(path) or "another process"
                raise RunLocked(f"{run_dir} is in use by another snakemake invocation ({holder}); wait for it to "
                                "end, then run again") from None
            held.append(fd)
            with contextlib.suppress(OSError):  # who holds it, for the refusal above: a full disk may not take it
                os.ftruncate(fd, 0)
                os.write(fd, f"pid {os.getpid()} on {platform.node()} since "
                             f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n".encode())
    except BaseException:
        for fd in held:
            os.close(fd)
        raise
    return held
