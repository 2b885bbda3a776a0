"""The nonlocal granular fluidity model in the annulus, and its amplitude fitted to measured shear rates.

The model (Kamrin & Koval 2012; Henann & Kamrin 2013): the fluidity
g = γ̇/μ obeys

    ξ² ∇²g = g − g_loc,     ξ = A d̄ / √|μ − μ_s|,

with the local fluidity of the local law, g_loc = I_loc(μ) √(P h/ρ₂) / (d̄ μ)
(the 2D inertial number of docs/rheology.md: √(P h/ρ₂)/d̄ = γ̇/I). The
local law is the one fitted to the study's flowing bins, inverted: the Jop
law gives I_loc = I₀ (μ − μ_s)/(μ₂ − μ) for μ_s < μ < μ₂ (0 below μ_s), held
at the largest I of the flowing bins (``I_cap``) where that is exceeded or μ
reaches μ₂, beyond which the law has no inverse. Kamrin & Koval and Henann &
Kamrin use the linear law μ = μ_s + b I, which this is at small I
(b = (μ₂ − μ_s)/I₀); with it the rates of the flowing bins near the ring,
where μ nears μ₂, came out ten times too low on the default study. In the annulus,
axisymmetric, it is the radial ODE g'' + g'/r = (g − g_loc)/ξ², linear in g
once μ(r) and P(r) are given (measured): :func:`solve` discretises it by
second-order finite differences on a fine grid, with zero flux (g' = 0) at
both rings: the "soft" condition Henann & Kamrin 2013 recommend (as quoted in
other NGF code; docs/rheology-literature.md). The shear rate follows as γ̇ = μ g.

:func:`fit_amplitude` fits A to the measured γ̇ of every bin of every run
(least squares of ln γ̇: the rates span decades) with the local μ(I) fit,
and gives a 95 % interval from the profile of the sum of squares (Δχ² = 3.84
with the residual variance as the error).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

#: Points of the fine radial grid the ODE is solved on.
GRID = 400
#: Range of A searched [-] (Henann & Kamrin 2013: A = 0.48 for glass beads, as quoted in NGF code;
#: docs/rheology-literature.md).
A_RANGE = (1e-3, 20.0)


def local_inertial_number(mu: np.ndarray, law: dict[str, float]) -> np.ndarray:
    """I_loc(μ): the Jop law inverted, 0 at μ <= μ_s, at most ``law["I_cap"]`` (see the module docstring)."""
    mu_s, mu_2, i_0, cap = law["mu_s"], law["mu_2"], law["I_0"], law["I_cap"]
    with np.errstate(divide="ignore", invalid="ignore"):
        i_loc = i_0 * (mu - mu_s) / (mu_2 - mu)
    i_loc = np.where(mu >= mu_2, cap, np.minimum(i_loc, cap))
    return np.where(mu > mu_s, i_loc, 0.0)


def local_fluidity(mu: np.ndarray, law: dict[str, float], rate_scale: np.ndarray) -> np.ndarray:
    """g_loc = I_loc(μ) · rate_scale / μ [1/s]; rate_scale = √(P h/ρ₂)/d̄."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(mu > 0, local_inertial_number(mu, law) * rate_scale / mu, 0.0)


def solve(r: np.ndarray, mu: np.ndarray, g_loc: np.ndarray, amplitude: float, diameter: float,
          mu_s: float) -> np.ndarray:
    """The fluidity g(r) of the annular ODE with zero flux at both ends of ``r``.

    Parameters
    ----------
    r : numpy.ndarray
        Increasing, evenly spaced radii [m] (the first and last are the walls).
    mu, g_loc : numpy.ndarray
        Stress ratio and local fluidity [1/s] at ``r``.
    amplitude, diameter, mu_s : float
        The nonlocal amplitude A, the mean diameter d̄ [m] and the local law's μ_s.
    """
    n, h = r.size, float(r[1] - r[0])
    inv_xi2 = np.abs(mu - mu_s) / (amplitude * diameter) ** 2
    # g'' + g'/r - g/ξ² = -g_loc/ξ², central differences; zero flux at the walls by a mirrored ghost point
    lower = 1 / h**2 - 1 / (2 * h * r)
    upper = 1 / h**2 + 1 / (2 * h * r)
    diag = -2 / h**2 - inv_xi2
    upper[0], lower[-1] = 2 / h**2, 2 / h**2
    m = scipy.sparse.diags([lower[1:], diag, upper[:-1]], [-1, 0, 1], format="csc")
    return scipy.sparse.linalg.spsolve(m, -g_loc * inv_xi2)


def predict(r_bins: np.ndarray, mu: np.ndarray, rate_scale: np.ndarray, law: dict[str, float],
            amplitude: float, diameter: float, walls: tuple[float, float]) -> np.ndarray:
    """The nonlocal shear rate γ̇ = μ g at the bin middles of one run [1/s].

    μ and the rate scale √(P h/ρ₂)/d̄ are interpolated linearly between the bin
    middles (held constant beyond them) onto a grid of :data:`GRID` points
    from wall to wall.
    """
    r = np.linspace(walls[0], walls[1], GRID)
    mu_f, scale_f = np.interp(r, r_bins, mu), np.interp(r, r_bins, rate_scale)
    g = solve(r, mu_f, local_fluidity(mu_f, law, scale_f), amplitude, diameter, law["mu_s"])
    return np.interp(r_bins, r, mu_f * g)


def local_rate(mu: np.ndarray, rate_scale: np.ndarray, law: dict[str, float]) -> np.ndarray:
    """The local law's shear rate γ̇ = I_loc(μ) · rate_scale [1/s] (0 where μ <= μ_s)."""
    return local_inertial_number(mu, law) * rate_scale


def fit_amplitude(runs: list[dict[str, Any]], law: dict[str, float], diameter: float) -> dict[str, Any] | None:
    """Fit A to the measured shear rates of the runs.

    Parameters
    ----------
    runs : list of dict
        Per run: ``r`` (bin middles [m]), ``mu``, ``rate_scale`` [1/s], ``shear_rate`` [1/s]
        (measured), ``use`` (bins whose rate enters the fit) and ``walls`` (inner, outer radius [m]).
    law : dict
        The local law: ``mu_s``, ``mu_2``, ``I_0`` (the Jop fit) and ``I_cap``.
    diameter : float
        Mean diameter d̄ [m].

    Returns
    -------
    dict or None
        ``A``, ``A_lo``, ``A_hi`` (95 %), ``rms_log`` (root-mean-square of ln
        γ̇ measured − predicted at A), ``rms_log_local`` (the same for the local
        law), ``points``; None with fewer than 3 usable bins.
    """
    pts = sum(int(np.sum(run["use"])) for run in runs)
    if pts < 3 or not (law["I_0"] > 0 and law["mu_2"] > law["mu_s"]):
        return None

    def sse(log_a: float) -> float:
        total = 0.0
        for run in runs:
            pred = predict(run["r"], run["mu"], run["rate_scale"], law, math.exp(log_a), diameter, run["walls"])
            u = run["use"]
            total += float(np.sum((np.log(run["shear_rate"][u]) - np.log(np.maximum(pred[u], 1e-300))) ** 2))
        return total

    grid = np.linspace(math.log(A_RANGE[0]), math.log(A_RANGE[1]), 61)
    values = np.array([sse(g) for g in grid])
    k = int(np.argmin(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = scipy.optimize.minimize_scalar(sse, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    log_a, s_min = float(best.x), float(best.fun)
    # profile interval: SSE(A) - SSE_min <= 3.84 sigma^2, sigma^2 the residual variance at the best A
    sigma2 = s_min / max(pts - 1, 1)
    level = s_min + 3.84 * sigma2

    def end(step: int) -> float:
        # walk the grid away from the best A until the profile passes the level, then solve for the crossing
        j = k
        while 0 <= j + step < grid.size and values[j + step] <= level:
            j += step
        if not 0 <= j + step < grid.size:
            return float(grid[j])  # the interval reaches the end of the searched range
        inner = log_a if j == k else float(grid[j])
        return float(scipy.optimize.brentq(lambda x: sse(x) - level, *sorted((inner, float(grid[j + step]))),
                                           xtol=1e-4))

    a_lo, a_hi = math.exp(min(end(-1), log_a)), math.exp(max(end(+1), log_a))
    local = []
    for run in runs:
        u = run["use"] & (run["mu"] > law["mu_s"])
        local += list(np.log(run["shear_rate"][u]) - np.log(local_rate(run["mu"][u], run["rate_scale"][u], law)))
    return {"A": math.exp(log_a), "A_lo": a_lo, "A_hi": a_hi, "rms_log": math.sqrt(s_min / pts),
            "rms_log_local": math.sqrt(float(np.mean(np.square(local)))) if local else None,
            "local_points": len(local), "points": pts,
            "lower_end_of_range": bool(k == 0), "upper_end_of_range": bool(k == grid.size - 1)}
