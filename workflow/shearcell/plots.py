"""Figures, one function per figure kind (PNG, labelled axes with units)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def _save(fig, path: str | Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def profile(table: pd.DataFrame, column: str, ylabel: str, title: str, path: str | Path,
            log: bool = False) -> None:
    """One curve per run of ``column`` against x/d (thesis figs 4.4-4.5 style).

    Parameters
    ----------
    table : DataFrame
        The study's long bin table (columns ``run, x_over_d`` and ``column``).
    """
    fig, ax = plt.subplots(figsize=(6, 4))
    for run, part in table.groupby("run", sort=False):
        ax.plot(part["x_over_d"], part[column], marker="o", ms=4, label=str(run))
    ax.set_xlabel("distance from inner ring x / d [-]")
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    _save(fig, path)


def time_development(ts: pd.DataFrame, transient: float, title: str, path: str | Path) -> None:
    """Domain-averaged sigma_D per snapshot and its 0.4 s moving average (thesis fig 4.1)."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ts["time"], ts["sigma_D"], color="0.7", lw=0.8, label=r"$\sigma_D$ snapshot")
    ax.plot(ts["time"], ts["sigma_D_ma"], color="C0", lw=1.8, label=r"$\sigma_D$, 0.4 s moving average")
    ax.axvline(transient, color="C3", ls="--", lw=1, label=f"transient cut {transient:g} s")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"domain mean $\sigma_D$ [Pa]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)
