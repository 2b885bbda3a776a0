"""Contact-law formulas against independent numbers."""

import numpy as np
from numpy.testing import assert_allclose

from shearcell import contact


def test_thesis_damping_maps_to_restitution_079():
    e = contact.restitution_from_tsuji_alpha(0.12)
    assert abs(e - 0.79) < 0.005
    assert_allclose(contact.tsuji_alpha(e), 0.12, rtol=1e-10)


def test_damping_out_of_range_is_rejected():
    import pytest

    with pytest.raises(ValueError, match="damping alpha"):
        contact.restitution_from_tsuji_alpha(2.0)


def test_hertz_collision_time_matches_integrated_collision():
    """Integrate m_eff x'' = -k x^(3/2) for an elastic collision and time it."""
    r, rho, E, nu, v = 0.005, 964.0, 6e8, 0.35, 1.0
    m_eff = 0.5 * contact.sphere_mass(r, rho)
    k = 4.0 / 3.0 * contact.effective_modulus(E, nu) * np.sqrt(0.5 * r)
    tc = contact.hertz_collision_time(r, rho, E, nu, v)
    dt = tc / 200000
    x, u, t = 0.0, v, 0.0
    while True:  # velocity Verlet until the overlap closes again
        a = -k * max(x, 0.0) ** 1.5 / m_eff
        x += u * dt + 0.5 * a * dt * dt
        a2 = -k * max(x, 0.0) ** 1.5 / m_eff
        u += 0.5 * (a + a2) * dt
        t += dt
        if x <= 0.0:
            break
    assert_allclose(t, tc, rtol=2e-3)


def test_sphere_mass():
    assert_allclose(contact.sphere_mass(0.005, 964.0), 964.0 * 4 / 3 * np.pi * 0.005**3)
