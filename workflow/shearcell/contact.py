"""The soft-sphere contact law: the one home of its formulas.

Everything that follows from the material parameters of thesis table 2.1 and
the Hertz collision time (thesis eq 2.6, 3.1) lives here and is imported by the
scene, the deck renderer and the tests; nothing else retypes these formulas.

Where the OCR text of the thesis is garbled, the standard published forms are
used (see ``docs/physics.md``):

* effective Young's modulus of two identical spheres
  ``E* = E / (2 (1 - nu**2))`` (thesis table 2.1 reads ``2(1 - sqrt(nu))``);
* the Hertz collision time of two identical spheres at normal impact speed v
  (Johnson 1985, eq 11.24)
  ``t_c = 2.868 (m_eff**2 / (R_eff E***2 v))**(1/5)``; thesis eq 2.6 has a
  dimensionally wrong exponent;
* Tsuji et al. (1992) damping ``eta_n = alpha sqrt(m_eff k_n) xi**(1/4)`` with
  ``k_n = 4/3 E* sqrt(R_eff)``; LAMMPS ``damping tsuji`` takes the restitution
  coefficient e and computes alpha(e) with Tsuji's polynomial fit, so the
  thesis's alpha is mapped to e by inverting that polynomial.
* LIGGGHTS's ``model hertz`` dashpot is
  ``eta_n = 2 sqrt(5/6) |beta| sqrt(S_n m_eff)``, ``S_n = 2 E* sqrt(R_eff xi)``,
  ``beta = ln e / sqrt(ln^2 e + pi^2)``: the same xi^(1/4) law with
  ``alpha = sqrt(5) |beta|``. :func:`restitution_for_beta_dashpot` gives the e
  that makes it the thesis's dashpot (alpha = 0.12 -> e = 0.845, not 0.788).
"""

from __future__ import annotations

import math

import numpy as np

#: Coefficients of Tsuji's alpha(e) polynomial, lowest order first, as used by
#: LAMMPS ``damping tsuji`` (pair_granular documentation).
TSUJI_POLY = (1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218)

#: Prefactor of the Hertz collision time, 2 * 1.4716 (Johnson 1985).
HERTZ_TC_PREFACTOR = 2.868


def sphere_mass(radius: np.ndarray | float, density: float) -> np.ndarray | float:
    """Mass of a sphere, ``4/3 pi r^3 rho`` [kg].

    The thesis simulates spheres (OpenFOAM, 3D); the 2D engine runs keep the
    sphere mass so that inertia and collision times match it.
    """
    return 4.0 / 3.0 * math.pi * np.asarray(radius) ** 3 * density


def effective_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """Effective Young's modulus E* of two identical elastic bodies [Pa]."""
    return youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))


def shear_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """Shear modulus ``G = E / (2 (1 + nu))`` [Pa]."""
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio))


def hertz_collision_time(
    radius: float, density: float, youngs_modulus: float, poisson_ratio: float, speed: float
) -> float:
    """Duration of an elastic Hertz collision of two equal spheres [s].

    Parameters
    ----------
    radius : float
        Sphere radius [m].
    density : float
        Material density [kg/m^3].
    youngs_modulus, poisson_ratio : float
        Elastic constants [Pa], [-].
    speed : float
        Normal approach speed [m/s], > 0.

    Returns
    -------
    float
        ``2.868 (m_eff^2 / (R_eff E*^2 v))^(1/5)`` with m_eff = m/2, R_eff = r/2.
    """
    if speed <= 0:
        raise ValueError(f"collision speed must be > 0 m/s, got {speed}")
    m_eff = 0.5 * float(sphere_mass(radius, density))
    r_eff = 0.5 * radius
    e_star = effective_modulus(youngs_modulus, poisson_ratio)
    return HERTZ_TC_PREFACTOR * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2


def tsuji_alpha(restitution: float) -> float:
    """Tsuji's damping scale alpha for a restitution coefficient e (polynomial fit)."""
    return float(sum(c * restitution**k for k, c in enumerate(TSUJI_POLY)))


def restitution_from_tsuji_alpha(alpha: float) -> float:
    """Invert :func:`tsuji_alpha`: the restitution e in (0, 1) that gives ``alpha``.

    alpha(e) decreases monotonically from 1.2728 at e = 0 to 0 at e = 1, so a
    bisection converges to machine precision. The thesis's alpha = 0.12 maps to
    e ~ 0.79.
    """
    lo, hi = 0.0, 1.0
    if not (tsuji_alpha(hi) < alpha < tsuji_alpha(lo)):
        raise ValueError(
            f"damping alpha must lie in ({tsuji_alpha(hi):.4g}, {tsuji_alpha(lo):.4g}), got {alpha}"
        )
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if tsuji_alpha(mid) > alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def restitution_for_beta_dashpot(alpha: float) -> float:
    """Restitution e for which the Hertz dashpot of LIGGGHTS equals Tsuji's with scale alpha.

    LIGGGHTS: ``eta_n = sqrt(5) |beta(e)| sqrt(m_eff k_n) xi^(1/4)`` with
    ``beta = ln e / sqrt(ln^2 e + pi^2)``, so ``|beta| = alpha / sqrt(5)`` and
    ``e = exp(-pi b / sqrt(1 - b^2))``.
    """
    b = alpha / math.sqrt(5.0)
    if not 0 < b < 1:
        raise ValueError(f"damping alpha must lie in (0, {math.sqrt(5.0):.4g}), got {alpha}")
    return math.exp(-math.pi * b / math.sqrt(1.0 - b * b))


def resting_overlap(radius: np.ndarray | float, density: float, youngs_modulus: float,
                    poisson_ratio: float, gravity: float) -> np.ndarray | float:
    """Static Hertz overlap of a sphere resting on a flat wall of its own material [m].

    The weight ``m g`` balances the Hertz force ``4/3 E* sqrt(r) xi^(3/2)`` of a
    sphere (radius r) on a half-space (R_eff = r), so
    ``xi = (3 m g / (4 E* sqrt(r)))^(2/3)``. The monolayer mode starts particles
    at this depth so that they rest on the floor from the first step.
    """
    r = np.asarray(radius, dtype=float)
    weight = sphere_mass(r, density) * gravity
    e_star = effective_modulus(youngs_modulus, poisson_ratio)
    return (3.0 * weight / (4.0 * e_star * np.sqrt(r))) ** (2.0 / 3.0)
