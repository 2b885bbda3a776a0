"""Damaged files and stale state (issue 18): a table-driven corpus on copies of a real tiny run.

Every case copies one analysed run (study ``test``, run ``r``, built once from
the ``tiny_run`` fixture, which is never modified), damages one file, and checks
that opening, reading or tabulating the run ends in one shearcell error (a
``ValueError``) whose one-line message names the damaged file, or, for
``status.csv``, in the expected status. The undamaged copy must still load and
analyse to the same tables.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT, TINY, TINY_ANALYSIS
from shearcell import atomic, layout, load_run
from shearcell.analysis import analyse
from shearcell.engines import DumpError as EnginesDumpError
from shearcell.engines.dumps import DumpError
from shearcell import config as sc_config
from shearcell.errors import RunDirError, ShearcellError
from shearcell.engines.readers import complete_blocks
from shearcell.rundir import copy_simulation
from shearcell.study.status import one_run_status, run_status
from shearcell.study.tables import study_summary, study_table

#: Modification times of the analysed copy: the simulation, then its log, then the analysis.
T_SIM, T_LOG, T_ANALYSIS, T_LATER = 1_700_000_000, 1_700_000_100, 1_700_000_200, 1_700_000_300
SIMULATION_FILES = ("scene.json", "deck.lmp", "atoms.data", "atoms.dump", "contacts.dump", "ring_torque.dat",
                    "circle_torque.dat", "profiles.dat", "run.json", "log.lammps")
ANALYSIS_FILES = ("bins.csv", "timeseries.csv", "summary.json")
LOG_INFO = "2026-01-01 00:00:00,000 INFO lammps 22 Jul 2025: 1.0 s wall, 1e6 atom-steps/s\n"


@pytest.fixture(scope="module")
def analysed(tiny_run, tmp_path_factory) -> Path:
    """A study folder ``test/`` holding the tiny run as ``r``, analysed like the workflow does (bin_run)."""
    root = tmp_path_factory.mktemp("damaged") / "results"
    run_dir = root / "test" / "r"
    shutil.copytree(tiny_run, run_dir)
    (run_dir / "logs").mkdir()
    shutil.move(run_dir / "simulate.log", run_dir / "logs" / "simulate.log")
    with open(run_dir / "logs" / "simulate.log", "a") as log:
        log.write(LOG_INFO)
    bins, ts, summary = analyse(load_run(run_dir, TINY_ANALYSIS))
    atomic.write_csv(run_dir / "timeseries.csv", ts)
    atomic.write_csv(run_dir / "bins.csv", bins)
    atomic.write_json(run_dir / "summary.json", summary)
    # explicit times, so that the status rules see the workflow's order whatever the clock did
    for name in SIMULATION_FILES:
        os.utime(run_dir / name, (T_SIM, T_SIM))
    os.utime(run_dir / "logs" / "simulate.log", (T_LOG, T_LOG))
    for name in ANALYSIS_FILES:
        os.utime(run_dir / name, (T_ANALYSIS, T_ANALYSIS))
    return run_dir


@pytest.fixture
def run_copy(analysed, tmp_path) -> Path:
    """A fresh copy of the analysed run (mtimes kept), in a study folder of its own."""
    dst = tmp_path / "results" / "test" / "r"
    shutil.copytree(analysed, dst)
    return dst


# ---- damage -----------------------------------------------------------------------
Damage = Callable[[Path], None]


def write(name: str, content: str | bytes) -> Damage:
    def damage(d: Path) -> None:
        (d / name).write_bytes(content if isinstance(content, bytes) else content.encode())
    return damage


def delete(name: str) -> Damage:
    return lambda d: (d / name).unlink()


def cut(name: str, keep: float | int) -> Damage:
    """Keep a fraction (float) or drop the last ``-keep`` bytes (negative int) of a file."""
    def damage(d: Path) -> None:
        raw = (d / name).read_bytes()
        n = int(len(raw) * keep) if isinstance(keep, float) else len(raw) + keep
        (d / name).write_bytes(raw[:n])
    return damage


def edit_json(name: str, edit: Callable[[dict], object]) -> Damage:
    def damage(d: Path) -> None:
        record = json.loads((d / name).read_text())
        edit(record)
        (d / name).write_text(json.dumps(record))
    return damage


def edit_text(name: str, edit: Callable[[str], str]) -> Damage:
    def damage(d: Path) -> None:
        (d / name).write_text(edit((d / name).read_text()))
    return damage


def edit_csv(name: str, edit: Callable[[pd.DataFrame], pd.DataFrame | None]) -> Damage:
    def damage(d: Path) -> None:
        df = pd.read_csv(d / name)
        out = edit(df)
        (out if out is not None else df).to_csv(d / name, index=False)
    return damage


def frames_of(text: str) -> list[str]:
    """The frames of a dump text, each starting with ``ITEM: TIMESTEP``."""
    return ["ITEM: TIMESTEP\n" + c for c in text.split("ITEM: TIMESTEP\n")[1:]]


def dump_frames(name: str, edit: Callable[[list[str]], list[str]]) -> Damage:
    return edit_text(name, lambda t: "".join(edit(frames_of(t))))


def cut_last_frame(name: str, fraction: float) -> Damage:
    """Cut the last frame of a dump after ``fraction`` of its bytes."""
    def edit(frames: list[str]) -> list[str]:
        return frames[:-1] + [frames[-1][: int(len(frames[-1]) * fraction)]]
    return dump_frames(name, edit)


def pop(key: str) -> Callable[[dict], None]:
    return lambda r: r.pop(key)


def setitem(path: str, value) -> Callable[[dict], None]:
    """Set ``a.b.c`` in a JSON record."""
    def edit(r: dict) -> None:
        *parents, last = path.split(".")
        for p in parents:
            r = r[p]
        r[last] = value
    return edit


def delitem(path: str) -> Callable[[dict], None]:
    def edit(r: dict) -> None:
        *parents, last = path.split(".")
        for p in parents:
            r = r[p]
        del r[last]
    return edit


BINARY = bytes(range(256)) * 4
DUMP_OF = {"atoms.dump", "contacts.dump"}


# ---- how a case is read -------------------------------------------------------------
def load(d: Path) -> None:
    load_run(d)


def drop_last_chunk(text: str) -> str:
    """A chunk file whose every block lacks its last chunk (consistent, but not the scene's chunk count)."""
    head, blocks = complete_blocks(text)
    out = [head]
    for _, block in blocks:
        top, *rows = block.splitlines(True)
        step, n, *count = top.split()  # fix ave/chunk's block line also has the total count
        out.append(" ".join([step, str(int(n) - 1), *count]) + "\n" + "".join(rows[:-1]))
    return "".join(out)


def chunk_table_cases(prefix: str, name: str, header: str, no_header: str) -> list[tuple]:
    """The damages every chunk table of the deck is checked against (circle sums, profiles).

    ``header`` starts the table's column-name line, ``no_header`` is the start of
    the error when that line is gone.
    """
    def reordered(t: str) -> str:
        head, blocks = complete_blocks(t)
        return head + "".join(x for _, x in blocks[:-2] + [blocks[-1], blocks[-2]])

    return [
        (f"{prefix}-missing", delete(name), analysis, DumpError, name, "missing, but deck.lmp writes it"),
        (f"{prefix}-empty", write(name, ""), analysis, DumpError, name, "empty; expected"),
        (f"{prefix}-header-only", edit_text(name, lambda t: complete_blocks(t)[0]), analysis, DumpError, name,
         "no blocks, but run.json says the run finished ok"),
        (f"{prefix}-binary", write(name, BINARY), analysis, DumpError, name, "not a text file"),
        (f"{prefix}-garbage", write(name, f"{header} a\nabc def\n"), analysis, DumpError, name,
         "damaged after block 0"),
        (f"{prefix}-cut-mid-block", cut(name, 0.7), analysis, DumpError, name, r"damaged after block \d+"),
        (f"{prefix}-lost-blocks", edit_text(name, lambda t: (lambda h, b: h + "".join(x for _, x in b[:-2]))(
            *complete_blocks(t))), analysis, DumpError, name, "before the last snapshot"),
        (f"{prefix}-out-of-order", edit_text(name, reordered), analysis, DumpError, name,
         "expected increasing steps"),
        (f"{prefix}-no-header", edit_text(name, lambda t: "".join(
            line for line in t.splitlines(True) if not line.startswith(header + " "))), analysis, DumpError, name,
         no_header),
        (f"{prefix}-other-chunks", edit_text(name, drop_last_chunk), analysis, DumpError, name, "chunks; expected"),
    ]


def frames(d: Path) -> None:
    list(load_run(d).frames())


def analysis(d: Path) -> None:
    analyse(load_run(d))


def bins(d: Path) -> None:
    study_table([str(d)])


def summary_row(d: Path) -> None:
    study_summary([str(d)])


def timeseries(d: Path) -> None:
    load_run(d).timeseries  # noqa: B018


# (id, damage, how it is read, error class, file named, message pattern)
CASES: list[tuple[str, Damage, Callable[[Path], None], type, str, str]] = [
    # scene.json
    ("scene-missing", delete("scene.json"), load, RunDirError, "scene.json", "missing"),
    ("scene-empty", write("scene.json", ""), load, RunDirError, "scene.json", "empty"),
    ("scene-garbage", write("scene.json", "{study: r,"), load, RunDirError, "scene.json", "not valid JSON"),
    ("scene-binary", write("scene.json", BINARY), load, RunDirError, "scene.json", "not a text file"),
    ("scene-truncated", cut("scene.json", 0.5), load, RunDirError, "scene.json", "not valid JSON"),
    ("scene-array", write("scene.json", "[1, 2]"), load, RunDirError, "scene.json", "JSON array"),
    ("scene-null", write("scene.json", "null"), load, RunDirError, "scene.json", "JSON null"),
    ("scene-string", write("scene.json", '"scene"'), load, RunDirError, "scene.json", "JSON string"),
    ("scene-no-parameters", edit_json("scene.json", pop("parameters")), load, RunDirError, "scene.json",
     "parameters missing"),
    ("scene-no-hash", edit_json("scene.json", pop("hash")), load, RunDirError, "scene.json", "hash missing"),
    ("scene-study-number", edit_json("scene.json", setitem("study", 7)), load, RunDirError, "scene.json",
     "study is 7"),
    ("scene-parameters-array", edit_json("scene.json", setitem("parameters", [1])), load, RunDirError,
     "scene.json", "parameters is a JSON array"),
    ("scene-packing-string", edit_json("scene.json", setitem("packing", "dense")), load, RunDirError,
     "scene.json", "packing is a JSON string"),
    ("scene-unknown-key", edit_json("scene.json", setitem("parameters.viscosity", 1.0)), load, RunDirError,
     "scene.json", "unknown parameters key.*'viscosity'"),
    ("scene-analysis-key-in-parameters", edit_json("scene.json", setitem("parameters.n_bins", 6)), load,
     RunDirError, "scene.json", "unknown parameters key.*'n_bins'"),
    ("scene-missing-key", edit_json("scene.json", delitem("parameters.diameter")), load, RunDirError,
     "scene.json", "diameter missing"),
    ("scene-wrong-type", edit_json("scene.json", setitem("parameters.diameter", "2 mm")), load, RunDirError,
     "scene.json", "parameters.diameter is \"2 mm\"; expected a finite number"),
    ("scene-float-seed", edit_json("scene.json", setitem("parameters.seed", 2.5)), load, RunDirError,
     "scene.json", "parameters.seed is 2.5; expected an integer"),
    ("scene-bool-as-string", edit_json("scene.json", setitem("parameters.confine", "yes")), load, RunDirError,
     "scene.json", "parameters.confine"),
    ("scene-nan", edit_text("scene.json", lambda t: re.sub(r'"friction": [^,]+', '"friction": NaN', t)), load,
     RunDirError, "scene.json", "parameters.friction is NaN"),
    ("scene-edited-value", edit_json("scene.json", setitem("parameters.friction", 0.123)), load, RunDirError,
     "scene.json", "does not match its parameters"),
    # run.json
    ("meta-garbage", write("run.json", "engine: lammps"), load, RunDirError, "run.json", "not valid JSON"),
    ("meta-empty", write("run.json", ""), load, RunDirError, "run.json", "empty"),
    ("meta-binary", write("run.json", BINARY), load, RunDirError, "run.json", "not a text file"),
    ("meta-truncated", cut("run.json", 0.7), load, RunDirError, "run.json", "not valid JSON"),
    ("meta-array", write("run.json", "[]"), load, RunDirError, "run.json", "JSON array"),
    ("meta-no-status", edit_json("run.json", pop("status")), load, RunDirError, "run.json", "status is null"),
    ("meta-bad-status", edit_json("run.json", setitem("status", "fine")), load, RunDirError, "run.json",
     "status is \"fine\""),
    ("meta-wall-time-string", edit_json("run.json", setitem("wall_time_s", "fast")), summary_row, RunDirError,
     "run.json", "wall_time_s is \"fast\""),
    ("meta-no-wall-time", edit_json("run.json", pop("wall_time_s")), summary_row, RunDirError, "run.json",
     "wall_time_s is \"missing\""),
    # summary.json
    ("summary-garbage", write("summary.json", "status: ok"), load, RunDirError, "summary.json", "not valid JSON"),
    ("summary-empty", write("summary.json", ""), load, RunDirError, "summary.json", "empty"),
    ("summary-binary", write("summary.json", BINARY), load, RunDirError, "summary.json", "not a text file"),
    ("summary-truncated", cut("summary.json", 0.5), load, RunDirError, "summary.json", "not valid JSON"),
    ("summary-array", write("summary.json", "[]"), load, RunDirError, "summary.json", "JSON array"),
    ("summary-missing-key", edit_json("summary.json", pop("analysis")), load, RunDirError, "summary.json",
     "analysis missing"),
    ("summary-extra-key", edit_json("summary.json", setitem("quality", "great")), load, RunDirError,
     "summary.json", "unknown key.*'quality'"),
    ("summary-bad-status", edit_json("summary.json", setitem("status", "great")), load, RunDirError,
     "summary.json", "status is \"great\""),
    ("summary-routes-number", edit_json("summary.json", setitem("routes", 1)), load, RunDirError,
     "summary.json", "routes is a JSON number; expected a JSON object or null"),
    ("summary-routes-extra-key", edit_json("summary.json", setitem("routes", {"agree": True})), load, RunDirError,
     "summary.json", "routes.n_intervals"),
    ("summary-analysis-unknown", edit_json("summary.json", setitem("analysis.smoothing", 3)), load, RunDirError,
     "summary.json", "unknown analysis key.*'smoothing'"),
    ("summary-analysis-type", edit_json("summary.json", setitem("analysis.n_bins", "six")), load, RunDirError,
     "summary.json", "analysis.n_bins is \"six\"; expected an integer"),
    ("summary-torque-balance-array", edit_json("summary.json", setitem("torque_balance", [])), load,
     RunDirError, "summary.json", "torque_balance is a JSON array"),
    ("summary-torque-balance-extra", edit_json("summary.json", setitem("torque_balance.fudge", 1)), load,
     RunDirError, "summary.json", "unknown key.*'torque_balance.fudge'"),
    ("summary-torque-balance-missing", edit_json("summary.json", delitem("torque_balance.balance")), load,
     RunDirError, "summary.json", "torque_balance.balance missing"),
    ("summary-spikes-object", edit_json("summary.json", setitem("spikes", {})), load, RunDirError,
     "summary.json", "spikes is a JSON object"),
    ("summary-reasons-string", edit_json("summary.json", setitem("torque_balance.reasons", "none")), load,
     RunDirError, "summary.json", "reasons"),
    # atoms.dump
    ("atoms-binary", write("atoms.dump", BINARY), frames, DumpError, "atoms.dump", "not a text file"),
    ("atoms-garbage", write("atoms.dump", "hello\nworld\n"), frames, DumpError, "atoms.dump", "not a LAMMPS dump"),
    ("atoms-empty", write("atoms.dump", ""), frames, DumpError, "atoms.dump", "empty"),
    ("atoms-cut-mid-frame", cut_last_frame("atoms.dump", 0.6), frames, DumpError, "atoms.dump",
     r"frame at step \d+ is truncated"),
    ("atoms-cut-mid-number", cut("atoms.dump", -3), frames, DumpError, "atoms.dump",
     r"frame at step \d+ is truncated.*last one cut"),
    ("atoms-cut-in-header", cut_last_frame("atoms.dump", 0.005), frames, DumpError, "atoms.dump",
     r"frame at step \d+ is cut in its header"),
    ("atoms-cut-after-timestep-item", dump_frames("atoms.dump", lambda f: f[:-1] + ["ITEM: TIMESTEP\n"]),
     frames, DumpError, "atoms.dump", r"has no valid step"),
    ("atoms-lost-last-frame", dump_frames("atoms.dump", lambda f: f[:-1]), frames, DumpError, "atoms.dump",
     "lost its last frames"),
    ("both-dumps-lost-last-frame", lambda d: (dump_frames("atoms.dump", lambda f: f[:-1])(d),
                                              dump_frames("contacts.dump", lambda f: f[:-1])(d)),
     frames, DumpError, "atoms.dump", r"ends at step \d+; run.json says the run finished"),
    ("dumps-lost-middle-frame", lambda d: (dump_frames("atoms.dump", lambda f: f[:2] + f[3:])(d),
                                           dump_frames("contacts.dump", lambda f: f[:2] + f[3:])(d)),
     frames, DumpError, "atoms.dump", r"frame 2 is at step \d+; expected step"),
    ("atoms-repeated-frame", dump_frames("atoms.dump", lambda f: f[:3] + f[2:]), frames, DumpError,
     "atoms.dump", r"follows step \d+; expected increasing steps"),
    ("atoms-non-numeric", edit_text("atoms.dump", lambda t: t[: t.rindex("\n", 0, -2)] + "\nabc\n"), frames,
     DumpError, "atoms.dump", "non-numeric value"),
    ("atoms-nul-bytes", edit_text("atoms.dump", lambda t: t[:-40] + "\0\0\0\0" + t[-36:]), frames,
     DumpError, "atoms.dump", "non-numeric value"),
    ("atoms-corrupt-header", edit_text("atoms.dump", lambda t: t.replace("ITEM: NUMBER OF ATOMS", "ITEM: N", 1)),
     frames, DumpError, "atoms.dump", "corrupt header"),
    # contacts.dump
    ("contacts-empty", write("contacts.dump", ""), frames, DumpError, "contacts.dump",
     "empty while .*atoms.dump has frames"),
    ("contacts-missing", delete("contacts.dump"), frames, DumpError, "contacts.dump", "missing beside"),
    ("contacts-binary", write("contacts.dump", BINARY), frames, DumpError, "contacts.dump", "not a text file"),
    ("contacts-cut-mid-frame", cut_last_frame("contacts.dump", 0.6), frames, DumpError, "contacts.dump",
     r"frame at step \d+ (is truncated|is cut in its header|holds a non-numeric value)"),
    ("contacts-lost-last-frame", dump_frames("contacts.dump", lambda f: f[:-1]), frames, DumpError,
     "contacts.dump", r"ends before step \d+"),
    ("contacts-wrong-columns", edit_text("contacts.dump", lambda t: re.sub(
        r"ITEM: ENTRIES (.*)\n", lambda m: "ITEM: ENTRIES " + " ".join(m.group(1).split()[:-2]) + "\n", t)),
     frames, DumpError, "contacts.dump", "truncated or corrupt|columns"),
    # ring_torque.dat
    ("torque-empty", write("ring_torque.dat", ""), analysis, DumpError, "ring_torque.dat",
     "empty, but run.json says the run finished ok"),
    ("torque-header-only", edit_text("ring_torque.dat", lambda t: "".join(
        line for line in t.splitlines(True) if line.startswith("#"))), analysis, DumpError, "ring_torque.dat",
     "empty, but run.json"),
    ("torque-binary", write("ring_torque.dat", BINARY), analysis, DumpError, "ring_torque.dat", "not a text file"),
    ("torque-garbage", write("ring_torque.dat", "# x\nabc def ghi\n"), analysis, DumpError, "ring_torque.dat",
     "not a ring-torque table"),
    ("torque-cut-line", cut("ring_torque.dat", -4), analysis, DumpError, "ring_torque.dat", "last line cut"),
    ("torque-lost-rows", edit_text("ring_torque.dat", lambda t: "".join(t.splitlines(True)[:-2])), analysis,
     DumpError, "ring_torque.dat", "before the last snapshot"),
    ("torque-out-of-order", edit_text("ring_torque.dat", lambda t: "".join(
        (lambda ls: ls[:-2] + [ls[-1], ls[-2]])(t.splitlines(True)))), analysis, DumpError, "ring_torque.dat",
     "expected increasing steps"),
    ("torque-two-columns", write("ring_torque.dat", "# x\n10 1.0\n"), analysis, DumpError, "ring_torque.dat",
     "expected 3 to 5 columns"),
    ("torque-servo-columns-under-volume-control", edit_text("ring_torque.dat", lambda t: "".join(
        line if line.startswith("#") else line.rstrip("\n") + " 0.11 10\n" for line in t.splitlines(True))),
     analysis, DumpError, "ring_torque.dat", "has the servo wall's columns"),
    # circle_torque.dat and profiles.dat
    *chunk_table_cases("circle", "circle_torque.dat", "# Row", "no '# Row"),
    *chunk_table_cases("profiles", "profiles.dat", "# Chunk", "no '# Row' or '# Chunk'"),
    ("profiles-a-value-renamed", edit_text("profiles.dat", lambda t: t.replace(" v_p_mrt ", " v_p_xyz ", 1)),
     analysis, DumpError, "profiles.dat", "no column v_p_mrt"),
    # run tables
    ("bins-foreign-column", edit_csv("bins.csv", lambda df: df.assign(mystery=1.0)), bins, RunDirError,
     "bins.csv", "unknown column.*'mystery'"),
    ("bins-missing-column", edit_csv("bins.csv", lambda df: df.drop(columns="sigma_T")), bins, RunDirError,
     "bins.csv", "sigma_T missing"),
    ("bins-renamed-column", edit_csv("bins.csv", lambda df: df.rename(columns={"sigma_D": "sigmaD"})), bins,
     RunDirError, "bins.csv", "sigma_D missing; unknown column.*'sigmaD'"),
    ("bins-empty", write("bins.csv", ""), bins, RunDirError, "bins.csv", "empty"),
    ("bins-binary", write("bins.csv", BINARY), bins, RunDirError, "bins.csv", "not a text file|not a CSV"),
    ("bins-header-only", edit_text("bins.csv", lambda t: t.splitlines(True)[0]), bins, RunDirError, "bins.csv",
     "a header and no rows"),
    ("bins-lost-row", edit_text("bins.csv", lambda t: "".join(t.splitlines(True)[:-1])), bins, RunDirError,
     "bins.csv", "holds 5 rows"),
    ("bins-non-numeric", edit_csv("bins.csv", lambda df: df.astype({"sigma_T": object}).assign(sigma_T="big")),
     bins, RunDirError, "bins.csv", "column sigma_T holds a non-numeric value"),
    ("bins-missing", delete("bins.csv"), bins, RunDirError, "bins.csv", "missing"),
    ("timeseries-foreign-column", edit_csv("timeseries.csv", lambda df: df.assign(extra=0)), timeseries,
     RunDirError, "timeseries.csv", "unknown column.*'extra'"),
    ("timeseries-missing-column", edit_csv("timeseries.csv", lambda df: df.drop(columns="time")), timeseries,
     RunDirError, "timeseries.csv", "time missing"),
]


@pytest.mark.parametrize("damage, read, error, name, pattern",
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_damaged_file_is_refused_with_one_line(run_copy, damage, read, error, name, pattern):
    damage(run_copy)
    with pytest.raises(error) as info:
        read(run_copy)
    message = str(info.value)
    assert isinstance(info.value, ShearcellError) and isinstance(info.value, ValueError)
    assert "\n" not in message, message
    assert str(run_copy / name) in message, message
    assert re.search(pattern, message), message


# ---- shared.json ----------------------------------------------------------------------
def _share(run_copy: Path, name: str = "s", study: str = "test", source: str = "test/r") -> Path:
    """A run of ``study`` that reuses run_copy's simulation: its own scene and analysis, no dumps."""
    d = run_copy.parent.parent / study / name
    d.mkdir(parents=True)
    for f in ("scene.json", "deck.lmp", "bins.csv", "timeseries.csv", "summary.json"):
        shutil.copy2(run_copy / f, d / f)
    (d / "shared.json").write_text(json.dumps({"source": source, "hash": load_run(run_copy).scene.hash}))
    return d


def test_shared_runs_read_their_source(run_copy, monkeypatch):
    """A good shared run (a sibling of the same study, as the workflow shares) loads, also by a relative path."""
    d = _share(run_copy)
    run = load_run(d)
    assert run.data_path == run_copy and run.meta["status"] == "ok" and run.simulated_in == "test/r"
    assert len(list(run.frames())) == len(list(load_run(run_copy).frames()))
    assert one_run_status(d) == ("ok", None)
    monkeypatch.chdir(d.parent)
    assert load_run(Path("s")).data_path.resolve() == run_copy.resolve()


#: The engine's outputs a copied run holds (run.json is the source's plus simulated_in).
COPIED_FILES = tuple(f for k, f in layout.ENGINE_OUTPUTS.items() if k != "meta")


def _copied(run_copy: Path, study: str = "other") -> Path:
    """A run of another study identical to run_copy: its own rendered inputs, then copy_simulation."""
    d = run_copy.parent.parent / study / run_copy.name
    d.mkdir(parents=True, exist_ok=True)
    for f in (layout.DECK, layout.RESUME_DECK, layout.DATA):
        if (run_copy / f).exists():
            shutil.copy(run_copy / f, d / f)
    record = json.loads((run_copy / layout.SCENE).read_text())
    atomic.write_json(d / layout.SCENE, {**record, "study": study})
    copy_simulation(run_copy, d, {run_copy / f: d / f for f in COPIED_FILES}, f"test/{run_copy.name}")
    return d


def test_a_copied_run_holds_its_own_simulation(run_copy):
    """A run copied from another study reads only its own folder: removing the source's study harms nothing."""
    (run_copy.parent.parent / "other" / run_copy.name).mkdir(parents=True)
    (run_copy.parent.parent / "other" / run_copy.name / layout.SHARED).write_text('{"source": "test/r"}')
    d = _copied(run_copy)  # and a shared.json of an older config goes
    assert not (d / layout.SHARED).exists()
    for f in COPIED_FILES:
        assert (d / f).read_bytes() == (run_copy / f).read_bytes() and not (d / f).samefile(run_copy / f), f
    meta = json.loads((d / layout.META).read_text())
    assert meta["simulated_in"] == "test/r"
    assert {k: v for k, v in meta.items() if k != "simulated_in"} == json.loads((run_copy / layout.META).read_text())
    n = len(list(load_run(run_copy).frames()))
    shutil.rmtree(run_copy.parent)  # the source's whole study
    run = load_run(d)
    assert run.data_path == d and run.simulated_in == "test/r" and len(list(run.frames())) == n
    assert one_run_status(d)[0] == "simulated"  # not binned yet: the workflow bins it like any other run


def test_a_copied_run_takes_the_profiles_per_particle_along(run_copy):
    """LIGGGHTS's profile_atoms.dump is no declared output, but bins.csv comes from it: it is copied, and a
    stale one of an earlier copy goes where the source has none."""
    (run_copy / layout.PROFILE_ATOMS).write_text("frames\n")
    d = _copied(run_copy)
    assert (d / layout.PROFILE_ATOMS).read_text() == "frames\n"
    (run_copy / layout.PROFILE_ATOMS).unlink()
    _copied(run_copy)
    assert not (d / layout.PROFILE_ATOMS).exists()


@pytest.mark.parametrize("value", [42, "/etc/passwd", "../x/r", "test/r/x", "test\nr", ["test", "r"]])
def test_a_damaged_simulated_in_is_refused_when_the_run_is_opened(run_copy, value):
    d = _copied(run_copy)
    edit_json("run.json", setitem("simulated_in", value))(d)
    with pytest.raises(RunDirError, match=r"run.json: simulated_in is .*; expected \"<study>/<run>\"") as info:
        load_run(d)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("what, pattern", [
    ("hash", r"scene.json: scene hash 111111111111, test/r has"),
    ("deck", r"deck.lmp: differs from the deck.lmp that test/r ran \(run.json deck_sha256\)"),
    ("data", r"atoms.data: differs from the atoms.data that test/r ran"),
    ("no-deck", r"deck.lmp: missing, so not the deck.lmp that test/r ran"),
])
def test_a_copy_of_another_scene_or_deck_is_refused(run_copy, what, pattern):
    """Copying needs the very scene and the very files the source ran; nothing is copied otherwise."""
    d = run_copy.parent.parent / "other" / run_copy.name
    d.mkdir(parents=True)
    for f in (layout.DECK, layout.DATA):
        shutil.copy(run_copy / f, d / f)
    record = json.loads((run_copy / layout.SCENE).read_text())
    if what == "hash":
        record["hash"] = "111111111111"
    elif what == "no-deck":
        (d / layout.DECK).unlink()
    else:
        name = layout.DECK if what == "deck" else layout.DATA
        (d / name).write_text((d / name).read_text() + "# edited\n")
    atomic.write_json(d / layout.SCENE, record)
    with pytest.raises(RunDirError, match=pattern) as info:
        copy_simulation(run_copy, d, {run_copy / f: d / f for f in COPIED_FILES}, "test/r")
    assert "\n" not in str(info.value)
    assert not any((d / f).exists() for f in COPIED_FILES + (layout.META,))


SHARED_CASES = [
    ("garbage", "source = test/r", "not valid JSON"),
    ("empty", "", "empty"),
    ("array", '["test/r"]', "JSON array"),
    ("no-source", "{}", "source is null"),
    ("source-number", '{"source": 42}', "source is 42"),
    ("parent", '{"source": "../r"}', "not of the form"),
    ("absolute", '{"source": "/etc/passwd"}', "not of the form"),
    ("climbs", '{"source": "test/../r"}', "not of the form"),
    ("dot-dot-run", '{"source": "test/.."}', "not of the form"),
    ("one-part", '{"source": "r"}', "not of the form"),
    ("three-parts", '{"source": "results/test/r"}', "not of the form"),
    ("backslash", '{"source": "test\\\\r"}', "not of the form"),
    ("trailing-newline", '{"source": "test/r\\n"}', "not of the form"),
    ("nonexistent", '{"source": "test/nothere"}', "has no .*scene.json"),
    ("other-study", '{"source": "other/r"}', "is in study other, this run in test"),
    ("itself", '{"source": "test/s"}', "this run itself"),
    ("chain", '{"source": "test/t"}', "shares another run's simulation itself"),
    ("other-hash", '{"source": "test/r", "hash": "000000000000"}', "shared.json says 000000000000"),
]


@pytest.mark.parametrize("content, pattern", [c[1:] for c in SHARED_CASES], ids=[c[0] for c in SHARED_CASES])
def test_damaged_shared_json_is_refused(run_copy, content, pattern):
    d = _share(run_copy)
    _share(run_copy, name="t")  # a shared run, for the chain case
    (d / "shared.json").write_text(content)
    with pytest.raises(RunDirError) as info:
        load_run(d)
    message = str(info.value)
    assert "\n" not in message and str(d / "shared.json") in message and re.search(pattern, message), message
    status, reason = one_run_status(d)
    assert status == "damaged" and reason == message


def test_shared_run_of_another_scene_is_refused(run_copy):
    other = run_copy.parent / "q"
    shutil.copytree(run_copy, other)
    edit_json("scene.json", setitem("hash", "111111111111"))(other)
    d = _share(run_copy, source="test/q")
    with pytest.raises(RunDirError, match=r"shared.json: source q has scene hash 111111111111"):
        load_run(d)


# ---- status ----------------------------------------------------------------------
FAILED_ATTEMPT = ("$ lmp -in resume.lmp -log log.lammps.part400\nERROR: Lost atoms: original 300 current 299\n"
                  "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\n"
                  '  File "simulate.py", line 12, in <module>\n'
                  "shearcell.engines.base.EngineError: lammps run in r failed: ERROR: Lost atoms\n")


def append_log(text: str, rule: str = "simulate") -> Damage:
    def damage(d: Path) -> None:
        log = d / "logs" / f"{rule}.log"
        with open(log, "a") as f:
            f.write(text)
        os.utime(log, (T_LATER, T_LATER))
    return damage


def touch(*names: str) -> Damage:
    def damage(d: Path) -> None:
        for name in names:
            os.utime(d / name, (T_LATER, T_LATER))
    return damage


def chain(*damages: Damage) -> Damage:
    def damage(d: Path) -> None:
        for f in damages:
            f(d)
    return damage


STATUS_CASES: list[tuple[str, Damage, str, str | None]] = [
    ("good", lambda d: None, "ok", None),
    ("resimulated-not-analysed", touch("run.json", "atoms.dump", "contacts.dump", "ring_torque.dat"),
     "simulated", "run.json is newer than"),
    ("simulation-removed", delete("run.json"), "stale", "run.json is missing"),
    ("dumps-rewritten", touch("atoms.dump"), "stale", "atoms.dump is newer than"),
    ("torque-rewritten", touch("ring_torque.dat"), "stale", "ring_torque.dat is newer than"),
    ("failed-after-analysis", chain(delete("run.json"), append_log(FAILED_ATTEMPT)), "failed",
     "lammps run in r failed: ERROR: Lost atoms"),
    ("failed-old-run-json-left", append_log(FAILED_ATTEMPT), "failed", "lammps run in r failed"),
    # another invocation held the run when this one tried: not a failure of the run (the other runs it)
    ("refused-while-another-simulates", chain(delete("run.json"), append_log(
        "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\n"
        "shearcell.engines.base.EngineError: r is being simulated by pid 7 on host; wait for it\n")),
     "stale", "running"),
    ("failed-before-engine-start", chain(delete("run.json"), append_log(
        "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\n"
        "shearcell.engines.base.EngineError: deck.lmp: sha256 differs from scene.json's; re-render\n")),
     "failed", "deck.lmp: sha256 differs"),
    ("engine-error-without-record", chain(delete("run.json"), append_log("$ lmp -in deck.lmp\nERROR: bad deck\n")),
     "failed", "ERROR: bad deck"),
    ("failure-then-success", chain(append_log(FAILED_ATTEMPT + "$ lmp -in resume.lmp\n" + LOG_INFO),
                                   touch("run.json"), touch("summary.json")), "ok", None),
    ("failure-then-newer-run-json", chain(append_log(FAILED_ATTEMPT), lambda d: os.utime(
        d / "run.json", (T_LATER + 10, T_LATER + 10))), "simulated", "run.json is newer than"),
    ("summary-garbage", write("summary.json", "{"), "damaged", "summary.json: not valid JSON"),
    ("summary-foreign-key", chain(edit_json("summary.json", setitem("x", 1)), touch("summary.json")), "damaged",
     "summary.json: unknown key"),
    ("run-json-garbage", chain(write("run.json", "{"), lambda d: os.utime(d / "run.json", (T_SIM, T_SIM))),
     "damaged", "run.json: not valid JSON"),
    ("scene-garbage", chain(write("scene.json", "{"), touch("summary.json")), "damaged",
     "scene.json: not valid JSON"),
    ("not-analysed", chain(*(delete(n) for n in ANALYSIS_FILES)), "simulated", None),
    # the analysis of this simulation failed (a full disk): failed with its reason, not "simulated"
    ("analysis-failed", chain(*(delete(n) for n in ANALYSIS_FILES), append_log(
        "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\nOSError: [Errno 28] No space left on "
        "device\n2026-01-01 00:01:00,000 ERROR OSError: No space left on device (ENOSPC, writing in r)\n",
        "bin_run")), "failed", "No space left on device (ENOSPC, writing in r)"),
    ("analysis-failed-then-redone", chain(append_log(
        "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\nOSError: [Errno 28] No space left on "
        "device\n", "bin_run"), touch("summary.json")), "ok", None),
    # a run that copies an earlier study's simulation: copy_run's refusal is its state
    ("copy-refused", chain(*(delete(n) for n in ANALYSIS_FILES + ("run.json",)), append_log(
        "2026-01-01 00:01:00,000 ERROR Traceback (most recent call last):\n"
        "shearcell.errors.RunDirError: deck.lmp: differs from the deck.lmp that a/r ran\n", "copy_run")),
     "failed", "deck.lmp: differs from the deck.lmp that a/r ran"),
    ("nothing-run", chain(*(delete(n) for n in ANALYSIS_FILES + ("run.json", "atoms.dump", "contacts.dump",
                                                                 "ring_torque.dat")),
                          lambda d: shutil.rmtree(d / "logs")), "pending", None),
]


@pytest.mark.parametrize("damage, status, reason", [c[1:] for c in STATUS_CASES], ids=[c[0] for c in STATUS_CASES])
def test_status_comes_from_the_current_state(run_copy, damage, status, reason):
    damage(run_copy)
    table = run_status([str(run_copy)])
    assert list(table.columns) == ["run", "status", "reason", "verdict", "verdict_reason"] and len(table) == 1
    got_status, got_reason = table.loc[0, "status"], table.loc[0, "reason"]
    assert got_status == status, (got_status, got_reason)
    # only an analysed run has a verdict; the tiny run is too short to test for drift
    got_verdict = table.loc[0, "verdict"]
    if status in ("ok", "unstable"):
        assert got_verdict in ("too short", "unstable"), got_verdict
    else:
        assert got_verdict is None or pd.isna(got_verdict), got_verdict
    if reason is None:
        assert got_reason is None or pd.isna(got_reason), got_reason
    else:
        assert reason in got_reason and "\n" not in got_reason, got_reason


# ---- good runs are not refused ------------------------------------------------------------
def test_the_undamaged_copy_loads_and_analyses_to_the_same_tables(run_copy):
    run = load_run(run_copy)
    assert run.scene.n_bins == TINY_ANALYSIS["n_bins"] and run.meta["status"] == "ok"
    n = len(list(run.frames()))
    assert n == run.scene.n_steps // run.scene.sample_every + 1
    bins, ts, summary = analyse(run)
    pd.testing.assert_frame_equal(bins.reset_index(drop=True), pd.read_csv(run_copy / "bins.csv"),
                                  check_dtype=False)
    assert json.loads(json.dumps(summary, default=float, allow_nan=True)).keys() == run.summary.keys()
    assert len(study_table([str(run_copy)])) == run.scene.n_bins
    assert study_summary([str(run_copy)]).loc[0, "status"] == "ok"
    assert np.isfinite(run.ring_torques(ts["time"].to_numpy())["torque_inner"].to_numpy()[1:]).all()


def test_dump_error_is_one_class_everywhere():
    assert EnginesDumpError is DumpError and issubclass(DumpError, ShearcellError)
    assert issubclass(RunDirError, ShearcellError) and issubclass(ShearcellError, ValueError)


# ---- the entry points: one line on stderr, no traceback --------------------------------------
_ENTRY = textwrap.dedent("""
    import runpy, sys, types
    sys.path.insert(0, {workflow!r})
    class Files(list):
        def __init__(self, items=(), **named):
            super().__init__(items); self.__dict__.update(named)
    snakemake = types.SimpleNamespace(
        log=[{log!r}], input=Files(scene={scene!r}), output=Files([{out!r}], bins={out!r}, summary={out!r},
        timeseries={out!r}), params=types.SimpleNamespace(analysis={analysis!r}, run_dirs=[{run_dir!r}],
        hash="000000000000", source="test/r", hashes={hashes!r}, groups={{}}), resources={{}}, config={config!r},
        wildcards=types.SimpleNamespace(study="test", run="r"))
    runpy.run_path({script!r}, init_globals={{"snakemake": snakemake}})
""")


@pytest.mark.parametrize("script, damage, name", [
    ("bin_run", write("atoms.dump", BINARY), "atoms.dump"),
    ("bin_run", write("contacts.dump", ""), "contacts.dump"),
    ("study_table", edit_csv("bins.csv", lambda df: df.assign(mystery=1.0)), "bins.csv"),
    ("share_run", write("scene.json", "{"), "scene.json"),
], ids=["bin_run-binary-dump", "bin_run-empty-contacts", "study_table-foreign-column", "share_run-garbage-scene"])
def test_entry_points_print_one_line(run_copy, tmp_path, script, damage, name):
    # the study table asks each run for the config's hash (this run's own, read before the damage)
    hashes = {run_copy.name: json.loads((run_copy / "scene.json").read_text(encoding="utf-8"))["hash"]}
    damage(run_copy)
    code = _ENTRY.format(workflow=str(ROOT / "workflow"), log=str(tmp_path / "rule.log"),
                         scene=str(run_copy / "scene.json"), out=str(tmp_path / "out"),
                         analysis=TINY_ANALYSIS, run_dir=str(run_copy), script=str(ROOT / "scripts" / f"{script}.py"),
                         hashes=hashes,
                         # the config asking for the tiny run as test/r (bin_run checks the run's scene against it)
                         config=sc_config.with_defaults({"scene": dict(TINY),
                                                         "studies": {"test": {"runs": [{"name": "r"}]}}}))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"shearcell {script}: "), proc.stderr
    assert str(run_copy / name) in lines[0], proc.stderr
    assert "Traceback" in (tmp_path / "rule.log").read_text()  # the log keeps the traceback
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["deck.lmp", "atoms.data"])
def test_a_run_re_rendered_after_its_simulation_is_refused(run_copy, name):
    """scene.json describes other inputs than the ones the engine ran (run.json's hashes): refused in one line."""
    record = json.loads((run_copy / "scene.json").read_text())
    assert json.loads((run_copy / "run.json").read_text())["deck_sha256"] == record["rendered"]["deck.lmp"]
    record["rendered"][name] = "0" * 64
    (run_copy / "scene.json").write_text(json.dumps(record))
    with pytest.raises(RunDirError, match=rf"run.json: the simulation ran another {re.escape(name)} .*re-rendered"):
        load_run(run_copy)
    assert one_run_status(run_copy)[0] == "damaged"


@pytest.mark.parametrize("analysis, words", [({"n_bins": 0}, "analysis.n_bins: 0 is not allowed"),
                                             ({"snapshot_stride": 0}, "analysis.snapshot_stride: 0"),
                                             ({"transient": -1}, "analysis.transient: -1")])
def test_load_run_refuses_bad_analysis_overrides_in_one_line(analysed, analysis, words):
    with pytest.raises(ShearcellError) as info:
        load_run(analysed, analysis)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_bin_run_refuses_a_run_its_config_did_not_ask_for(run_copy, tmp_path):
    """The run folder holds another invocation's simulation (its config asks for friction 0.3): one line."""
    code = _ENTRY.format(workflow=str(ROOT / "workflow"), log=str(tmp_path / "rule.log"),
                         scene=str(run_copy / "scene.json"), out=str(tmp_path / "out"),
                         analysis=TINY_ANALYSIS, run_dir=str(run_copy), script=str(ROOT / "scripts" / "bin_run.py"),
                         hashes={},
                         config=sc_config.with_defaults({"scene": {**TINY, "friction": 0.3},
                                                         "studies": {"test": {"runs": [{"name": "r"}]}}}))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "scene.json: records simulation" in lines[0] and "asked for" in lines[0], lines
    assert not (tmp_path / "out").exists()
