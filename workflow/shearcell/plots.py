"""Figures, one function per figure kind: labelled axes with units on every panel.

Each function draws into the matplotlib ``Axes`` it is given (an array of them
for a multi-panel figure, shaped as the function documents) or into a new
figure when none is given, and returns what it drew into; :func:`save` writes
the figure to a PNG. Drawing and saving apart let a notebook place a panel in
a figure of its own and let the tests read the labels and series back.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from . import stress  # noqa: E402

#: The x axis of every radial profile.
X_OVER_D = "distance from inner ring x / d [-]"


def _finite(value: Any) -> bool:
    """True for a finite number (fits written to JSON store NaN as null)."""
    return isinstance(value, (int, float)) and np.isfinite(value)


def title(study: str, what: str, figure: str | None = None, subtitle: str = "") -> str:
    """A figure title: study, quantity, the thesis figure it regenerates, and the shared parameters."""
    head = f"{study}: {what}" + (f" (thesis fig {figure})" if figure else "")
    # a long subtitle wrapped, so that no line runs off a 6-inch figure
    return head + (f"\n{_wrapped(subtitle, 78)}" if subtitle else "")


def _axes(ax: Axes | None, figsize: tuple[float, float]) -> Axes:
    """The given Axes, or the Axes of a new figure."""
    return ax if ax is not None else plt.subplots(figsize=figsize)[1]


def _grid(axes: np.ndarray | None, shape: tuple[int, int], figsize: tuple[float, float],
          **kw: Any) -> np.ndarray:
    """The given Axes as an array of ``shape``, or those of a new figure."""
    if axes is None:
        axes = plt.subplots(*shape, figsize=figsize, squeeze=False, **kw)[1]
    return np.asarray(axes, dtype=object).reshape(shape)


def save(drawn: Axes | np.ndarray, path: str | Path) -> None:
    """Write the figure of ``drawn`` (what a plot function returned) to ``path`` (PNG, 150 dpi) and close it."""
    fig = np.ravel(np.asarray(drawn, dtype=object))[0].figure
    if fig.get_layout_engine() is None:  # figures made with a layout engine (constrained) lay out themselves
        fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


#: Appended to the legend entry of a run whose verdict is not ``converged`` (shearcell.verdict).
NOT_CONVERGED = " (not converged)"


def run_style(run: str, labels: dict[str, str] | None, converged: dict[str, bool] | None) -> dict[str, Any]:
    """Legend label and line style of one run: its parameter values, and dashed with hollow markers
    (and ``(not converged)`` in the legend) where its verdict is not ``converged``.

    Parameters
    ----------
    run : str
        The run's name.
    labels : dict, optional
        Run name -> legend label (:func:`shearcell.config.legend_labels`); default the run name.
    converged : dict, optional
        Run name -> whether its verdict is ``converged``; default every run is drawn as converged.
    """
    label = (labels or {}).get(run, str(run))
    if converged is None or converged.get(run, True):
        return {"label": label, "ls": "-"}
    return {"label": label + NOT_CONVERGED, "ls": "--", "mfc": "none"}


def profile(table: pd.DataFrame, column: str, ylabel: str, title: str, ax: Axes | None = None,
            log: bool = False, labels: dict[str, str] | None = None,
            converged: dict[str, bool] | None = None) -> Axes:
    """One curve per run of ``column`` against x/d, with error bars where the table has them.

    Parameters
    ----------
    table : DataFrame
        The study's long bin table (columns ``run, x_over_d``, ``column`` and
        optionally ``column + "_err"``, the standard error).
    ylabel : str
        The y-axis label, with its unit.
    ax : Axes, optional
        Where to draw; default a new figure.
    labels, converged : dict, optional
        Legend labels and verdicts by run (:func:`run_style`).
    """
    ax = _axes(ax, (6, 4))
    err = f"{column}_err"
    for run, part in table.groupby("run", sort=False):
        yerr = part[err] if err in part else None
        ax.errorbar(part["x_over_d"], part[column], yerr=yerr, marker="o", ms=4, capsize=2,
                    **run_style(run, labels, converged))
    ax.set_xlabel(X_OVER_D)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return ax


def _wrapped(text: str, width: int = 80) -> str:
    """A title whose every line fits the figure: long lines wrapped at ``width`` characters."""
    return "\n".join(textwrap.fill(line, width) for line in text.splitlines())


def time_development(ts: pd.DataFrame, summary: dict[str, Any], title: str, ax: Axes | None = None) -> Axes:
    """Domain-averaged sigma_D per snapshot, its 0.4 s moving average, the cut and the spikes (fig 4.1).

    The steady start is marked only where the drift test found the averaging
    window steady (``summary["steady"]["verdict"]``); the run's verdict
    (:func:`shearcell.verdict.judge`) heads the title.
    """
    ax = _axes(ax, (6, 4))
    ax.plot(ts["time"], ts["sigma_D"], color="0.7", lw=0.8, label=r"$\sigma_D$ snapshot")
    ax.plot(ts["time"], ts["sigma_D_ma"], color="C0", lw=1.8, label=r"$\sigma_D$, 0.4 s moving average")
    steady = (summary.get("steady") or {}).get("verdict")
    if summary.get("status", "ok") != "ok":
        ax.text(0.5, 0.5, f"unstable run:\n{summary['reason']}", transform=ax.transAxes, ha="center",
                va="center", wrap=True, color="C3")
    else:
        if steady == "steady":
            ax.axvline(summary["steady_state_start"], color="C2", ls="-", lw=1,
                       label=f"steady from {summary['steady_state_start']:.2g} s (MSER-5, drift test passed)")
        ax.axvline(summary["cut"], color="C3", ls="--", lw=1,
                   label=f"averages from {summary['cut']:.2g} s" + ("" if steady == "steady" else
                                                                    f" (window {steady or 'not tested'})"))
    if "spike" in ts and ts["spike"].any():
        sp = ts[ts["spike"] == 1]
        ax.plot(sp["time"], sp["sigma_D"], "v", color="C1", ms=5, label=f"spikes ({len(sp)})")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"domain mean $\sigma_D$ [Pa]")
    head = f"verdict: {summary['verdict']}\n" if summary.get("verdict") else ""
    ax.set_title(_wrapped(head + title), fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return ax


def velocity(table: pd.DataFrame, title: str, ax: Axes | None = None, labels: dict[str, str] | None = None,
             converged: dict[str, bool] | None = None) -> Axes:
    """u_theta / (Omega R) against x/d on a log scale, one curve per run, with error bars."""
    return profile(table, "u_theta_norm", r"$u_\theta / (\Omega R)$ [-]", title, ax, log=True, labels=labels,
                   converged=converged)


def torque(table: pd.DataFrame, balances: dict[str, dict[str, Any]], title: str, axes: np.ndarray | None = None,
           labels: dict[str, str] | None = None, verdicts: dict[str, str] | None = None) -> np.ndarray:
    """The torque balance of every run: the torque carried through each radius, and both ring torques.

    One panel per run, on a linear axis in mN·m: the profile the balance
    judges (``torque_balance.measure``: the circle torque the engine samples,
    else the Lätzel torque profile) with its error bars, the inner ring's
    torque and minus the outer ring's as bands of ± one standard error; in
    steady state all three agree. Each panel's title holds the run's legend
    label and its verdict.

    Parameters
    ----------
    table : DataFrame
        The study's long bin table (``run``, ``x_over_d``, the measure's column and its ``_err``).
    balances : dict
        Run name -> ``summary.json["torque_balance"]``.
    axes : array of Axes, optional
        One per run (flattened in run order); default a new figure of up to three columns.
    labels, verdicts : dict, optional
        Run name -> legend label and verdict.

    Returns
    -------
    numpy.ndarray
        The Axes, one per run.
    """
    runs = list(dict.fromkeys(table["run"]))
    ncol = min(3, max(1, len(runs)))
    nrow = -(-len(runs) // ncol) or 1
    if axes is None:
        axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow + 0.6), squeeze=False,
                            layout="constrained")[1]
    flat = np.ravel(np.asarray(axes, dtype=object))
    for ax in flat[len(runs):]:
        ax.set_visible(False)
    for ax, run in zip(flat, runs):
        part, tb = table[table["run"] == run], balances.get(run, {})
        measure = tb.get("measure", "torque_profile")
        if measure not in part or not np.isfinite(part[measure]).any():
            measure = "torque_profile"
        verdict = (verdicts or {}).get(run)
        style = {"ls": "-"} if verdict in (None, "converged") else {"ls": "--", "mfc": "none"}
        ax.errorbar(part["x_over_d"], 1e3 * part[measure], yerr=1e3 * part[f"{measure}_err"], marker="o", ms=4,
                    capsize=2, color="C0", label=_MEASURE_LABELS.get(measure, measure), **style)
        for key, sign, color, text in (("torque_inner", 1, "k", "inner ring"),
                                       ("torque_outer", -1, "C3", "outer ring, sign flipped")):
            mean, err = tb.get(key), tb.get(f"{key}_err")
            if not _finite(mean):
                continue
            m, e = 1e3 * sign * mean, 1e3 * err if _finite(err) else 0.0
            ax.axhline(m, color=color, lw=1, ls="-" if sign > 0 else "--")
            ax.axhspan(m - e, m + e, color=color, alpha=0.15, lw=0, label=f"{text} {m:.3g} ± {e:.2g} mN m")
        ax.set_xlabel(X_OVER_D, fontsize=8)
        ax.set_ylabel("torque through radius r [mN m]", fontsize=8)
        ax.set_title(f"{(labels or {}).get(run, run)}: {verdict or 'no verdict'}", fontsize=9)
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
    flat[0].figure.suptitle(_wrapped(title), fontsize=9)
    return flat[:len(runs)]


#: Plain-language names of the torque profiles (bins.csv and bins_cg.csv columns).
_MEASURE_LABELS = {
    "torque_sampled": "through circles, sampled every few steps in the engine",
    "torque_profile": "from the stress in radial bins (snapshots)",
}


def torque_cg(bins: pd.DataFrame, bins_cg: pd.DataFrame, balance: dict[str, Any], title: str,
              ax: Axes | None = None) -> Axes:
    """One run's torque through each radius by three routes, with the ring torques (issue 19).

    Parameters
    ----------
    bins : DataFrame
        The run's bins.csv (``x_over_d``, ``torque_profile``, ``torque_circle``, ``torque_sampled`` and
        their ``_err``; the circles, at ``r_circle``, are drawn at their bin's x, at most d/20 away).
    bins_cg : DataFrame
        Its bins_cg.csv (``x_over_d``, ``torque_profile``, ``torque_sampled`` and their ``_err``).
    balance : dict
        ``summary.json["torque_balance"]``: ``torque_inner``, ``torque_outer`` and their errors
        (absent in an unstable run: then only the profiles are drawn).
    ax : Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    Axes
        Error-bar series (Lätzel, kernel CG and the circle from the snapshots and, where the engine
        samples the circles, the kernel CG and the circle from its samples), the inner-ring torque as
        a line with its error band, minus the outer-ring torque as a dashed line.
    """
    ax = _axes(ax, (6, 4))
    for table, column, label, marker in ((bins, "torque_profile", "stress in radial bins (Lätzel), snapshots", "o"),
                                         (bins_cg, "torque_profile", "smoothed stress (kernel CG), snapshots", "s"),
                                         (bins_cg, "torque_sampled", "smoothed stress (kernel CG), engine samples",
                                          "v"),
                                         (bins, "torque_circle", "force across circles, snapshots", "^"),
                                         (bins, "torque_sampled", "force across circles, engine samples", "D")):
        if column == "torque_sampled" and (column not in table or not np.isfinite(table[column]).any()):
            continue  # no engine samples (LIGGGHTS, older runs)
        ax.errorbar(table["x_over_d"], 1e3 * table[column], yerr=1e3 * table[f"{column}_err"], marker=marker,
                    ms=4, capsize=2, label=label)
    # summary.json writes NaN as null: a missing or null torque is not drawn
    got = {k: 1e3 * balance[k] if _finite(balance.get(k)) else np.nan
           for k in ("torque_inner", "torque_inner_err", "torque_outer")}
    inner, err, outer = got["torque_inner"], got["torque_inner_err"], -got["torque_outer"]
    if np.isfinite(inner):
        ax.axhline(inner, color="k", lw=1.2, label=f"inner ring {inner:.3g} mN m")
        if np.isfinite(err):
            ax.axhspan(inner - err, inner + err, color="k", alpha=0.12, lw=0)
    if np.isfinite(outer):
        ax.axhline(outer, color="0.4", ls="--", lw=1.2, label=f"outer ring (sign flipped) {outer:.3g} mN m")
    ax.set_xlabel(X_OVER_D)
    ax.set_ylabel("torque carried across r [mN m]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return ax


def units_from_schema(schema: dict[str, Any]) -> dict[str, str]:
    """Scene parameter -> its unit: the first ``[...]`` of its schema description, ``-`` for a bare number.

    Parameters
    ----------
    schema : dict
        The config schema (:func:`shearcell.config.load_schema`).
    """
    units = {}
    for key, sub in schema["properties"]["scene"]["properties"].items():
        found = re.search(r"\[([^\]]+)\]", str(sub.get("description", "")))
        types = np.atleast_1d(sub.get("type", []))
        if found:
            units[key] = found.group(1)
        elif {"number", "integer"} & set(types):  # counts and ratios: the schema states no unit for them
            units[key] = "-"
    return units


def stability_map(summary: pd.DataFrame, overrides: dict[str, dict[str, Any]], values: dict[str, dict[str, Any]],
                  title: str, axes: np.ndarray | None = None, units: dict[str, str] | None = None) -> np.ndarray:
    """Each run placed at the value of the parameter it changes: ok (green, top row) or unstable (red X, bottom).

    An ok run whose verdict is not ``converged`` is a hollow green circle,
    keyed "ok (not converged)" in the legend of the top panel: it ran stably,
    but its numbers cannot be quoted.

    Parameters
    ----------
    summary : DataFrame
        The study's summary table (columns ``run, status, reason`` and
        optionally ``verdict``; a run without one is drawn as before the verdict).
    overrides : dict
        Run name -> the parameters it sets on top of the study's base scene; a
        run setting none is the reference and appears on every panel.
    values : dict
        Run name -> all its parameters (to place the reference runs).
    axes : array of Axes, optional
        One per changed parameter (sorted by name); default a new figure.
    units : dict, optional
        Parameter -> unit for the x labels (:func:`units_from_schema`).

    Returns
    -------
    numpy.ndarray
        The Axes, shape ``(n_parameters, 1)``.
    """
    keys = sorted({k for over in overrides.values() for k in over}) or ["(none)"]
    status = dict(zip(summary["run"], summary["status"]))
    unconverged = set(summary["run"][_unconverged(summary)])
    # the three kinds of point, and the legend key of those drawn (an unstable run is its own kind already)
    kinds = {"ok": {"marker": "o", "color": "C2"},
             "ok" + NOT_CONVERGED: {"marker": "o", "color": "C2", "mfc": "white"},
             "unstable": {"marker": "X", "color": "C3"}}
    drawn = set()
    axes = _grid(axes, (len(keys), 1), (6, 1.4 + 1.1 * len(keys)))
    for ax, key in zip(axes[:, 0], keys):
        points = [(over[key], run) for run, over in overrides.items() if key in over]
        points += [(values[run][key], run) for run, over in overrides.items() if not over and key in values[run]]
        numbers = [v for v, _ in points if isinstance(v, (int, float))]
        for value, run in points:
            ok = status.get(run) == "ok"
            kind = ("ok" + NOT_CONVERGED if run in unconverged else "ok") if ok else "unstable"
            drawn.add(kind)
            ax.plot(value, int(ok), ls="none", ms=9, **kinds[kind])
            ax.annotate(run, (value, int(ok)), textcoords="offset points", xytext=(0, 8), ha="center", fontsize=7)
        if numbers and min(numbers) > 0 and max(numbers) / min(numbers) > 20:
            ax.set_xscale("log")
        ax.set_yticks([0, 1], ["unstable", "ok"], fontsize=7)
        ax.set_ylim(-0.6, 1.8)
        ax.set_ylabel("outcome", fontsize=8)
        unit = (units or {}).get(key)
        ax.set_xlabel(f"{key} [{unit}]" if unit else key, fontsize=8)
    if "ok" + NOT_CONVERGED in drawn:  # handles of their own: the panels' lines stay one per run
        handles = [plt.Line2D([], [], ls="none", ms=7, **kinds[k]) for k in kinds if k in drawn]
        axes[0, 0].legend(handles, [k for k in kinds if k in drawn], fontsize=7, loc="upper right")
    note = ", hollow: ok, not converged" if "ok" + NOT_CONVERGED in drawn else ""
    axes[0, 0].figure.suptitle(title + f"  (green: ok, red X: unstable{note})", fontsize=9)
    return axes


def _regime_guides(ax, x: pd.Series, y: pd.Series) -> None:
    """Dotted guide lines of slope n = 0 (quasi-static), 1 (viscous) and 2 (Bagnold, inertial)."""
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return
    lx, ly = np.log10(x[ok]), np.log10(y[ok])
    xs = np.logspace(lx.min(), lx.max(), 2)
    x0, y0 = 10 ** lx.mean(), 10 ** ly.mean()
    for n, style in ((0, ":"), (1, "-."), (2, "--")):
        ax.plot(xs, y0 * (xs / x0) ** n, style, color="0.5", lw=0.8)
        ax.annotate(f"n={n}", (xs[-1], y0 * (xs[-1] / x0) ** n), fontsize=7, color="0.4",
                    textcoords="offset points", xytext=(2, 0))


#: A monolayer particle whose centre is this fraction of its diameter above its
#: resting height on the floor is climbing a neighbour (thesis fig 4.11a).
LIFT_FRACTION = 0.05


def lifted(atoms: pd.DataFrame) -> np.ndarray:
    """Which particles of a monolayer snapshot (columns ``z, radius``) are off the floor."""
    return (atoms["z"] - atoms["radius"]).to_numpy() > LIFT_FRACTION * 2 * atoms["radius"].to_numpy()


def verdict_note(verdict: str | None) -> str:
    """What a per-run figure's title adds for the run's verdict: ``" — not converged: drifting"``, or nothing.

    Nothing for a converged run or one without a verdict (not analysed).
    """
    return "" if verdict in (None, "converged") else f" — not converged: {verdict}"


def packing(first: tuple[float, pd.DataFrame], last: tuple[float, pd.DataFrame], inner: float, outer: float,
            thickness: float, title: str, axes: np.ndarray | None = None, lid: float | None = None,
            verdict: str | None = None) -> np.ndarray:
    """Particles of the first and last snapshot, coloured by their stress trace (thesis figs 4.8, 4.11, cover).

    The particle stress trace is ``-(M_xx + M_yy) / (pi r^2 h)`` [Pa] (compression
    positive), on a log colour scale; particles without compression are grey.
    In the monolayer mode, particles lifted off the floor by more than
    :data:`LIFT_FRACTION` of their diameter (climbing a neighbour, thesis fig 4.11a) are outlined in red
    and counted. The run's ``verdict`` (:mod:`shearcell.verdict`), where it is
    not ``converged``, ends the title's first line (:func:`verdict_note`).

    Returns
    -------
    numpy.ndarray
        The two Axes (first, last snapshot), shape ``(2,)``.
    """
    from matplotlib.collections import EllipseCollection
    from matplotlib.colors import LogNorm

    frames = [first, last]
    traces = [stress.trace(*(stress.from_moments(df[c].to_numpy(), np.pi * df["radius"].to_numpy() ** 2,
                                                 thickness) for c in ("mxx", "myy")))
              for _, df in frames]
    positive = np.concatenate([t[t > 0] for t in traces])
    hi = np.percentile(positive, 99.5) if positive.size else 1.0
    norm = LogNorm(vmin=hi / 1e3, vmax=hi)
    # constrained layout: the shared colour bar and the equal-aspect panels fit without cropping
    axes = _grid(axes, (1, 2), (10, 5.2), layout="constrained")[0]
    fig = axes[0].figure
    for ax, (t, df), trace in zip(axes, frames, traces):
        xy = df[["x", "y"]].to_numpy()
        d = 2 * df["radius"].to_numpy()
        grey = trace <= 0
        for mask, kw in ((grey, {"facecolors": "0.85"}), (~grey, {"array": np.clip(trace[~grey], norm.vmin, None),
                                                                  "cmap": "inferno", "norm": norm})):
            ax.add_collection(EllipseCollection(d[mask], d[mask], 0, units="xy", offsets=xy[mask],
                                                offset_transform=ax.transData, edgecolors="0.3",
                                                linewidths=0.2, **kw))
        label = f"t = {t:.3g} s"
        if "z" in df:
            up = lifted(df)
            ax.add_collection(EllipseCollection(d[up], d[up], 0, units="xy", offsets=xy[up],
                                                offset_transform=ax.transData, facecolors="none",
                                                edgecolors="red", linewidths=0.8))
            label += f", {int(up.sum())} off the floor (red)"
        for radius in (inner, outer):
            ax.add_patch(plt.Circle((0, 0), radius, fill=False, color="k", lw=1))
        ax.set_xlim(-outer * 1.02, outer * 1.02)
        ax.set_ylim(-outer * 1.02, outer * 1.02)
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.tick_params(labelsize=7)
    sm = plt.cm.ScalarMappable(norm=norm, cmap="inferno")
    fig.colorbar(sm, ax=list(axes), shrink=0.8, label=r"particle stress trace $\sigma^p_T$ [Pa]")
    head, _, rest = title.partition("\n")  # on the head line, not after a long subtitle
    fig.suptitle(head + verdict_note(verdict) + (f"\n{rest}" if rest else ""), fontsize=9)
    return axes


def shear_rate(curves: pd.DataFrame, fits: dict[str, Any], title: str, axes: np.ndarray | None = None) -> np.ndarray:
    """System shear stress against shear rate, both definitions, slope fits per solid fraction (fig 4.14).

    Returns
    -------
    numpy.ndarray
        The two Axes (Tardos rate, local rate), shape ``(2,)``.
    """
    axes = _grid(axes, (1, 2), (9, 4), sharey=True)[0]
    slopes = {(f["solid_fraction"], f["shear_rate"]): f for f in fits["slopes"] if f.get("range", "all") == "all"}
    for ax, rate, label in ((axes[0], "tardos", r"$\Omega R/H$ (eq 2.16)"),
                            (axes[1], "local", "local, eq 2.15 (area mean)")):
        for k, (alpha, part) in enumerate(curves.groupby("solid_fraction")):
            x, y = part[f"shear_rate_{rate}"], part["tau"]
            f = slopes.get((alpha, rate), {})
            lab = f"α = {alpha:g}"
            if _finite(f.get("n")):
                lab += f": n = {f['n']:.2f}" + (f" [{f['n_lo']:.2f}, {f['n_hi']:.2f}]"
                                                  if _finite(f.get("n_lo")) else "")
                xs = np.logspace(np.log10(x.min()), np.log10(x.max()), 20)
                ax.plot(xs, f["A"] * xs ** f["n"], color=f"C{k}", lw=1, alpha=0.7)
            ax.plot(x, y, "o", color=f"C{k}", label=lab)
            _hollow_unconverged(ax, part, x, y)
        _not_converged_key(ax, curves)
        _regime_guides(ax, curves[f"shear_rate_{rate}"], curves["tau"])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"shear rate {label} [1/s]")
        ax.set_ylabel(r"system mean shear stress $\sigma_D$ [Pa]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[0].figure.suptitle(title + " (n = log-log slope, 95 % interval)", fontsize=9)
    return axes


def _unconverged(table: pd.DataFrame) -> np.ndarray:
    """Rows of a per-run table (a ``verdict`` column) whose run is not converged; none without the column."""
    if "verdict" not in table:
        return np.zeros(len(table), bool)
    return (table["verdict"].fillna("converged") != "converged").to_numpy()


def _hollow_unconverged(ax: Axes, part: pd.DataFrame, x: pd.Series, y: pd.Series) -> None:
    """Redraw the points of unconverged runs hollow (white face over the filled marker)."""
    bad = _unconverged(part)
    if bad.any():
        colour = ax.lines[-1].get_color()
        ax.plot(np.asarray(x)[bad], np.asarray(y)[bad], "o", color=colour, mfc="white", ms=5.5)


def _not_converged_key(ax: Axes, table: pd.DataFrame) -> None:
    """A legend entry explaining the hollow markers, where some run is not converged."""
    if _unconverged(table).any():
        ax.plot([], [], "o", color="0.3", mfc="white", label="hollow: run not converged")


def mu_of_i(curves: pd.DataFrame, fits: dict[str, Any], title: str, ax: Axes | None = None) -> Axes:
    """Effective friction tau/P against the inertial number, with the mu(I) fit where there is one."""
    ax = _axes(ax, (6, 4))
    for k, (alpha, part) in enumerate(curves.groupby("solid_fraction")):
        ax.plot(part["inertial_number_tardos"], part["mu_eff"], "o", color=f"C{k}", label=f"α = {alpha:g}")
        _hollow_unconverged(ax, part, part["inertial_number_tardos"], part["mu_eff"])
    _not_converged_key(ax, curves)
    fit = fits.get("mu_of_I")
    if fit:
        i_num = np.logspace(np.log10(curves["inertial_number_tardos"].min()),
                            np.log10(curves["inertial_number_tardos"].max()), 100)
        ax.plot(i_num, fit["mu_s"] + (fit["mu_2"] - fit["mu_s"]) / (fit["I_0"] / i_num + 1), "k-", lw=1,
                label=f"mu_s={fit['mu_s']:.3f}, mu_2={fit['mu_2']:.3f}, I_0={fit['I_0']:.3g}")
    ax.set_xscale("log")
    ax.set_xlabel(r"inertial number $I = \dot\gamma d \sqrt{\rho/P}$ ($\dot\gamma = \Omega R/H$) [-]")
    ax.set_ylabel(r"$\mu_{eff} = \sigma_D / P$ [-]")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return ax


def _band(ax: Axes, f: Any, fit: dict[str, Any], names: tuple[str, ...], x: np.ndarray, label: str,
          positive: tuple[str, ...] = ()) -> None:
    """A fitted law and the band between its parameters' 95 % interval ends (every combination's extremes).

    The parameters in ``positive`` (a scale such as I_0) keep their lower end above a tenth of the value.
    """
    best = f(x, *(fit[n] for n in names))
    ends = [(max(fit[f"{n}_lo"], 0.1 * fit[n]) if n in positive else fit[f"{n}_lo"], fit[f"{n}_hi"]) for n in names]
    corners = np.array([f(x, *c) for c in np.array(np.meshgrid(*ends)).reshape(len(names), -1).T])
    ax.fill_between(x, corners.min(axis=0), corners.max(axis=0), color="k", alpha=0.12, lw=0)
    ax.plot(x, best, "k-", lw=1.2, label=label)


def rheology(table: pd.DataFrame, fits: dict[str, Any], title: str, axes: np.ndarray | None = None,
             labels: dict[str, str] | None = None, converged: dict[str, bool] | None = None) -> np.ndarray:
    """μ and Φ of every bin against I (log), coloured by run; the fitted local laws with their bands.

    Three panels side by side (``axes`` of shape (3,)): μ(I), Φ(I), and the
    shear rate against x/d per run with the local law's and the nonlocal
    model's (rheology.csv's prediction columns). Filled markers are the
    flowing bins the μ(I) and Φ(I) fits use, hollow ones the rest (wall bins,
    I below the threshold). A run that is not converged (``converged``) is
    drawn with crosses and "(not converged)" in the legend: the fits leave its
    bins out where some run is converged, and where none is (rheology.json
    ``includes_unconverged``) the fits' legend entries say they include them;
    ``labels`` name the runs by their parameter values.
    """
    from .study.rheology import dilatancy, jop

    axes = _grid(axes, (1, 3), (16, 4.2)).ravel()
    ok = table[np.isfinite(table["inertial_number"]) & (table["inertial_number"] > 0)]
    for k, (run, part) in enumerate(ok.groupby("run", sort=False)):
        run_label = run_style(run, labels, converged)["label"]
        marker = "x" if run_label.endswith(NOT_CONVERGED) else "o"
        for flowing in (1, 0):
            sel = part[part["flowing"] == flowing]
            style = dict(color=f"C{k % 10}", ls="none", marker=marker, ms=4,
                         mfc=f"C{k % 10}" if flowing else "none", label=run_label if flowing else None)
            axes[0].errorbar(sel["inertial_number"], sel["mu_local"], yerr=sel["mu_local_err"], **style)
            axes[1].errorbar(sel["inertial_number"], sel["solid_fraction"], yerr=sel["solid_fraction_err"], **style)
    flow = ok[ok["flowing"] == 1]
    caveat = " (fit includes unconverged runs)" if fits.get("includes_unconverged") else ""
    if len(flow):
        x = np.logspace(np.log10(flow["inertial_number"].min()), np.log10(flow["inertial_number"].max()), 200)
        if (mu := fits.get("mu_of_I")):
            _band(axes[0], jop, mu, ("mu_s", "mu_2", "I_0"), x,
                  f"μ_s = {mu['mu_s']:.3f}, μ₂ = {mu['mu_2']:.3f}, I₀ = {mu['I_0']:.3g}{caveat}",
                  positive=("I_0",))
        if (phi := fits.get("phi_of_I")):
            _band(axes[1], dilatancy, phi, ("phi_max", "a"), x,
                  f"Φ_max = {phi['phi_max']:.3f}, a = {phi['a']:.3g}{caveat}")
    finite = ok["mu_local"].to_numpy(float)
    finite = finite[np.isfinite(finite)]
    if finite.size:  # a creeping or wall bin can carry a huge ratio: the scale follows the bulk of the bins
        axes[0].set_ylim(0, 1.15 * float(np.percentile(finite, 95)))
    axes[0].set_ylabel(r"$\mu = |\sigma_{r\theta} + \sigma^k_{r\theta}| / P$ [-]")
    axes[1].set_ylabel(r"solid fraction $\Phi$ [-]")
    nl = fits.get("nonlocal")
    for k, (run, part) in enumerate(table.groupby("run", sort=False)):
        part = part.sort_values("bin")
        good = part["shear_rate"] > 0
        run_label = run_style(run, labels, converged)["label"]
        axes[2].errorbar(part.loc[good, "x_over_d"], part.loc[good, "shear_rate"], yerr=part.loc[good, "shear_rate_err"],
                         color=f"C{k % 10}", ls="none", marker="x" if run_label.endswith(NOT_CONVERGED) else "o",
                         ms=4, label=run_label)
        if nl:
            axes[2].plot(part["x_over_d"], part["shear_rate_nonlocal"], "-", color=f"C{k % 10}", lw=1)
            axes[2].plot(part["x_over_d"], part["shear_rate_local_law"].where(part["shear_rate_local_law"] > 0),
                         ":", color=f"C{k % 10}", lw=1)
    if nl:
        axes[2].plot([], [], "k-", lw=1, label=f"nonlocal, A = {nl['A']:.2g} [{nl['A_lo']:.2g}, {nl['A_hi']:.2g}]")
        axes[2].plot([], [], "k:", lw=1, label="local law")
    axes[2].set_yscale("log")
    axes[2].set_xlabel(X_OVER_D)
    axes[2].set_ylabel(r"shear rate $\dot\gamma = |\partial_r u_\theta - u_\theta / r|$ [1/s]")
    axes[2].grid(alpha=0.3, which="both")
    axes[2].legend(fontsize=7)
    for ax in axes[:2]:
        ax.set_xscale("log")
        ax.set_xlabel(r"inertial number $I = \dot\gamma \bar d \sqrt{\rho_2 / (P h)}$ [-]")
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axes[0].figure.suptitle(title, fontsize=9)
    return axes


#: Highest relative error the Pareto panels show; larger ones are named at the top edge.
CAP = 0.6

#: Marker of each cost basis in the Pareto panels (colour C0, C1, C2 in this order).
COST_MARKERS = {"measured": "o", "until": "s", "shared": "^"}


def _number_labels(ax: Axes, x: np.ndarray, y: np.ndarray, numbers: np.ndarray) -> None:
    """Each point's setting number next to it; points that would print on top of each other share one label.

    Points closer than 4 % of the axes (in its own, possibly log, coordinates)
    are one group, labelled "3,5,8" once, so a cluster of settings near the
    reference stays legible.
    """
    ax.get_xlim(), ax.get_ylim()  # settle any pending autoscaling before reading the transforms
    to_axes = ax.transAxes.inverted()
    pos = to_axes.transform(ax.transData.transform(np.column_stack([x, y])))
    left = list(np.argsort(pos[:, 0]))
    while left:
        i = left.pop(0)
        near = [j for j in left if np.hypot(*(pos[j] - pos[i])) < 0.04]
        left = [j for j in left if j not in near]
        ax.annotate(",".join(str(numbers[k]) for k in [i, *near]), (x[i], y[i]), fontsize=7,
                    textcoords="offset points", xytext=(4, 3))


def _pareto_panel(ax: Axes, ok: pd.DataFrame, measure: Any, numbers: np.ndarray) -> None:
    """One measure's error against the speed-up; filled: resolved, open: inside the noise; a black cross
    over a setting that is not converged (open markers already mean something here)."""
    from .study.tradeoff import pareto_front  # lazily: the other figures need no run reading

    x, y, e = ok["speedup_steps"].to_numpy(), np.abs(ok[measure.value].to_numpy()), ok[measure.noise].to_numpy()
    resolved = (ok[measure.resolved].astype(bool).to_numpy() if measure.resolved in ok
                else np.ones(len(ok), dtype=bool))
    for i, (basis, marker) in enumerate(COST_MARKERS.items()):
        m = (ok["cost_basis"] == basis).to_numpy()
        label = f"cost {basis}"  # once per basis, on whichever of its two series is drawn first
        for sel, face in ((m & resolved, f"C{i}"), (m & ~resolved, "none")):
            if sel.any():
                ax.errorbar(x[sel], y[sel], yerr=e[sel], fmt=marker, ms=5, capsize=2, color=f"C{i}", mfc=face,
                            label=label)
                label = None
    bad = _unconverged(ok)
    if bad.any():
        ax.plot(x[bad], y[bad], "x", color="k", ms=7, mew=1.2, label="×: not converged")
    front = pareto_front(1 / x, y)
    order = np.argsort(x[front])
    ax.plot(x[front][order], y[front][order], "-", color="C3", lw=1, alpha=0.6, label="Pareto front")
    ax.axhline(0.05, color="0.5", ls=":", lw=1)
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))  # 2, not 2 x 10^0
    ax.xaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    # an outlier (a changed cell) must not flatten the rest: cap the axis, name what lies above
    top = min(float(np.nanmax(y + np.nan_to_num(e))) * 1.1, CAP)
    ax.set_ylim(min(0.0, float(np.nanmin(y - np.nan_to_num(e)))) - 0.02, top)
    above = y > top
    _number_labels(ax, x[~above], y[~above], numbers[~above])
    if above.any():  # marked at the edge, numbered and valued in one note
        ax.plot(x[above], np.full(above.sum(), top), "^", color="C3", ms=6, clip_on=False)
        names = ", ".join(f"{n}: {yi:.3g}" for n, yi in zip(numbers[above], y[above]))
        ax.text(0.02, 0.97, textwrap.fill(f"above the axis: {names}", 60), transform=ax.transAxes,
                fontsize=6, color="C3", va="top", bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    ax.set_xlabel("speed-up over the reference (atom-steps) [-]")
    ax.set_ylabel(measure.label)
    ax.grid(alpha=0.3, which="both")


def tradeoff(table: pd.DataFrame, title: str, axes: np.ndarray | None = None) -> np.ndarray:
    """Error against speed-up per setting (Pareto plot), error bars = the noise of each error.

    One panel per measure of the trade-off table
    (:data:`shearcell.study.tradeoff.MEASURES`: the L2 errors of the sigma_D/sigma_T
    and u_theta/(Omega R) profiles, the relative errors of sigma_T raw and
    stiffness-scaled, of the inner-ring torque and of the torque carried
    across the gap) against the speed-up in atom-steps. The settings on the
    Pareto front (none faster and more accurate) are joined. Points carry
    their setting's number; the key beside the panels maps numbers to
    settings and what they change. A setting whose ``verdict`` column is not
    ``converged`` (a replica not converged) is crossed out in black and
    marked "(not converged)" in the key.

    Returns
    -------
    numpy.ndarray
        The Axes, shape ``(2, 3)``, in the order of the measures.
    """
    from .study.tradeoff import MEASURES

    ok = table[table["status"] == "ok"].reset_index(drop=True)
    numbers = np.arange(1, len(ok) + 1)
    ring = ("ring_torque.dat" if "torque_from" in ok and (ok["torque_from"] == "ring_torque.dat").all()
            else "snapshots")
    axes = _grid(axes, (2, 3), (17, 8), layout="constrained")
    for ax, measure in zip(axes.flat, MEASURES):
        _pareto_panel(ax, ok, measure, numbers)
        ax.set_title(measure.title.format(torque_from=ring), fontsize=9)
    axes.flat[0].legend(fontsize=7)
    fig = axes.flat[0].figure
    changed = ok["changed"] if "changed" in ok else pd.Series("", index=ok.index)
    late = np.where(_unconverged(ok), NOT_CONVERGED, "")
    key = [f"{n}  {run}: {what}{note}" for n, run, what, note in zip(numbers, ok["run"], changed, late)]
    handles = [plt.Line2D([], [], linestyle="none") for _ in key]
    outside = fig.get_layout_engine() is not None  # 'outside' needs a layout engine to make room
    fig.legend(handles, key, loc="outside right upper" if outside else "center right", fontsize=7,
               title="settings", title_fontsize=8, handlelength=0, handletextpad=0, frameon=False)
    n = sorted(set(ok["n_replicas"])) if "n_replicas" in ok else [1]
    reps = (f"{n[0]} replica{'s' if n[0] > 1 else ''} per setting" if len(n) == 1
            else f"{n[0]}-{n[-1]} replicas per setting")
    fig.suptitle(title + f"\n({reps}; error bars: noise of each error; filled: resolved, open: inside the noise;"
                 " dotted: 5 %)", fontsize=9)
    return axes


def tradeoff_profiles(profiles: pd.DataFrame, reference: str, title: str,
                      axes: np.ndarray | None = None, converged: dict[str, bool] | None = None) -> np.ndarray:
    """Where each setting's profiles differ from the reference's: means on top, differences below.

    Two columns, sigma_D/sigma_T and u_theta/(Omega R) (log scale) against
    x/d. Top: each setting's replica mean with its error bars, the reference in black.
    Bottom: setting minus reference with the noise of that difference; the
    grey band is the reference's own error, so a difference inside it is
    noise. A setting that is not converged is drawn dashed with hollow
    markers and "(not converged)" in the legend (:func:`run_style`).

    Parameters
    ----------
    profiles : DataFrame
        ``tradeoff_profiles.csv`` (:func:`shearcell.study.tradeoff.tradeoff_profiles`).
    reference : str
        The reference setting's name.
    axes : array of Axes, optional
        Shape ``(2, 2)``; default a new figure.
    converged : dict, optional
        Setting name -> whether it is converged (tradeoff.csv's ``verdict``);
        default every setting is drawn as converged.

    Returns
    -------
    numpy.ndarray
        The Axes, shape ``(2, 2)``: rows means and differences, columns the two profiles.
    """
    # (column, label, log scale on top: the velocity falls by orders of magnitude across the gap)
    panels = (("deviatoric_fraction", r"$\sigma_D/\sigma_T$", False), ("u_theta_norm", r"$u_\theta/\Omega R$", True))
    axes = _grid(axes, (2, 2), (12, 8), sharex=True)
    settings = list(dict.fromkeys(profiles["setting"]))
    colours = plt.get_cmap("tab20")
    for j, (col, label, log) in enumerate(panels):
        top, bottom = axes[0, j], axes[1, j]
        if log:
            top.set_yscale("log")
        for i, name in enumerate(settings):
            part = profiles[profiles["setting"] == name]
            x = part["x_over_d"].to_numpy()
            style = run_style(name, None, converged)  # dashed and hollow where not converged
            if name == reference:
                top.errorbar(x, part[col], yerr=part[col + "_err"], fmt="o", color="k", ms=4, lw=2, capsize=2,
                             zorder=3, **{**style, "label": f"{name} (reference)" + style["label"][len(name):]})
                band = part["d_" + col + "_err"].to_numpy()
                bottom.fill_between(x, -band, band, color="0.8", label=f"{name}'s own error")
                continue
            colour = colours((i % 20) / 20 + 0.025)
            top.errorbar(x, part[col], yerr=part[col + "_err"], fmt="o", color=colour, ms=3, lw=1, capsize=2,
                         **style)
            bottom.errorbar(x, part["d_" + col], yerr=part["d_" + col + "_err"], fmt="o", color=colour, ms=3,
                            lw=1, capsize=2, **{**style, "label": None})
        bottom.axhline(0.0, color="k", lw=1)
        top.set_ylabel(f"{label} [-]")
        bottom.set_ylabel(f"{label} − reference [-]")
        for ax in (top, bottom):
            ax.set_xlabel(X_OVER_D)
            ax.xaxis.set_tick_params(labelbottom=True)  # shared x: the top row keeps its own tick labels
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2)
    axes[1, 0].legend(fontsize=7, loc="best")
    axes[0, 0].figure.suptitle(title + "\n(error bars: replica scatter / √n, or the noise of each difference)",
                               fontsize=9)
    return axes
