"""The torque carried through circles about the axis: the method of planes, for circles.

The particles whose centres lie inside a circle of radius rho exchange
angular momentum with the rest of the cell only in three ways: by the
contacts whose branch line (centre to centre, or centre to a ring's contact
point) crosses the circle, by particles whose centres cross it, and by the
floor and lid under them (monolayer mode). Each contact force acts at its
contact point c, so its moment ``(c x f)_z`` changes the orbital plus spin
angular momentum of the particle it acts on, and the two partners' moments
cancel. Hence, with no weights and no bins,

    T(rho) = C(rho) + K(rho) + B(rho)

is the torque carried outward through the circle (positive when it carries
the inner ring's drive, as ``torque_profile``): ``C`` the moment of the
force the inner end of each crossing branch line exerts on its outer end,
``K`` the flux of angular momentum carried by the centres that cross,
``B`` minus the floor and lid torque on the particles inside. Its time
mean in a steady state is the inner ring's torque at every radius.

The flux K is a delta function on the circle in a snapshot; it is sampled
over a shell ``|r - rho| < delta`` (:data:`SHELL_HALF_WIDTH`), and C and B
are averaged over the same shell, so that the shell-averaged T is the mean
over ``rho' in [rho - delta, rho + delta]`` of the exact T(rho'): constant
in a steady state for any delta. All three use one kernel,
:func:`shell_step`, and its derivative. See docs/physics.md,
"The torque through a circle".

The circles lie on the edges of the deck's radial chunks
(:func:`circle_radii`), so that the contact part can also be taken from the
chunk sums the engine samples once per collision time (``circle_torque.dat``,
:func:`sampled_contact`): the particles inside a circle take, from every force
on them, the inner ring's torque less the torque carried through the circle
(and, in the monolayer mode, what the floor and lid give them), so
``C + B = T_inner - sum_i h_i (x_i f_i + tau_i)_z`` with ``h`` the shell-averaged
step, taken at the middle of each particle's chunk. The snapshots catch few of
the brief contacts next to a dilute layer; these samples catch every contact once.
"""

from __future__ import annotations

import math

import numpy as np

from ..engines import Wall
from ..scene import Scene
from ..stress import contact_branches, rows_of
from .base import Reducer
from .fields import INERTIA_FACTOR
from .snapshot import Snapshot

#: Half-width of the shell over which the circle torque is sampled, in particle diameters
#: (at most the circle's distance to the nearer ring).
SHELL_HALF_WIDTH = 0.5

#: Per-snapshot kinetic sums of each circle (column order of :attr:`CircleTorque.kin`), each
#: summed over the particles weighted by the shell density ``1 / (2 delta)``:
#: m, m v_t, m r v_r, m r v_r v_t, I, I omega, I v_r, I v_r omega.
KIN_SUMS = ("m", "m_vt", "m_r_vr", "m_r_vr_vt", "i", "i_w", "i_vr", "i_vr_w")


def shell_step(x: np.ndarray, delta: float) -> np.ndarray:
    """The share of the shell ``[rho - delta, rho + delta]`` lying beyond a point: ``x = rho - r``.

    ``clip((x + delta) / (2 delta), 0, 1)``: 1 when the whole shell lies
    outside radius r, 0 when it lies inside, the Heaviside step H(rho - r)
    averaged over the shell. Its derivative in rho is the shell density
    ``1 / (2 delta)`` on ``|x| < delta``.
    """
    return np.clip((x + delta) / (2.0 * delta), 0.0, 1.0)


def circle_radii(scene: Scene, r_mid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The circles of the circle torque: the chunk edge nearest each bin middle, and its shell half-width.

    The deck's chunks (:attr:`~shearcell.scene.Scene.circle_chunk_width`, d/10)
    put a circle within d/20 of its bin's middle radius; its half-width delta
    is the whole number of chunks nearest :data:`SHELL_HALF_WIDTH` diameters,
    at most its distance to the nearer ring, so the shell starts and ends on
    chunk edges, as :func:`sampled_contact` needs.

    Returns
    -------
    radii, delta : numpy.ndarray
        Circle radii and shell half-widths [m], one per bin.
    """
    width, lo = scene.circle_chunk_width, scene.circle_chunk_lo
    # edge k of the chunks lies at lo + k width; edges strictly inside the gap: k = 1 ... k_max
    k_max = int(math.floor((scene.outer_radius - lo) / width - 1e-9))
    k = np.clip(np.rint((np.asarray(r_mid, float) - lo) / width), 1, k_max).astype(int)
    radii = lo + k * width
    room = np.minimum(radii - scene.inner_radius, scene.outer_radius - radii)
    j = np.minimum(max(1, round(SHELL_HALF_WIDTH * scene.diameter / width)), np.floor(room / width + 1e-9))
    return radii, np.maximum(j, 0.5) * width


def sampled_contact(tz: np.ndarray, r_lo: np.ndarray, r_hi: np.ndarray, radii: np.ndarray,
                    delta: np.ndarray) -> np.ndarray:
    """Shell mean of ``sum_i H(rho - r_i) (x_i f_i + tau_i)_z`` from chunk sums.

    Each chunk's sum is weighted with the shell-averaged step :func:`shell_step`
    at the chunk's middle radius. The shell's ends lie on chunk edges
    (:func:`circle_radii`), so the step is linear within every chunk and its
    middle value is the chunk's mean weight: exact for particles spread evenly
    across a chunk, and off by at most a chunk width over the shell's width,
    ``(r_hi - r_lo) / (4 delta)`` (2.5 % for d/10 chunks and delta = d/2), for
    one that sits at a chunk's edge.

    Parameters
    ----------
    tz : numpy.ndarray
        ``(n, n_chunks)`` sums over each chunk's particles of their z torque about the axis [N m].
    r_lo, r_hi : numpy.ndarray
        The chunks' inner and outer radii [m].
    radii, delta : numpy.ndarray
        Circle radii and shell half-widths [m].

    Returns
    -------
    numpy.ndarray
        ``(n, n_circles)`` [N m].
    """
    middle = 0.5 * (np.asarray(r_lo, float) + np.asarray(r_hi, float))
    return tz @ shell_step(np.asarray(radii, float)[None, :] - middle[:, None], np.asarray(delta, float)[None, :])


def branch_segments(snapshot: Snapshot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The radial extent of every branch line of a snapshot, and the torque it carries outward.

    Returns
    -------
    lo, hi : numpy.ndarray
        Radii of the inner and outer ends [m]: the two centres of a pair
        contact; the inner ring's contact point and the centre; the centre and
        the outer ring's contact point.
    torque : numpy.ndarray
        z moment about the axis, ``(c x f)_z``, of the force that the inner end
        exerts on the outer end, taken at the contact point c [N m]. For a pair
        c is the middle of the overlap on the line of centres (as in
        :func:`shearcell.stress.force_moments`; the in-plane part of the 3D
        line in the monolayer mode).
    """
    frame = snapshot.frame
    atoms, contacts, walls = frame.atoms, frame.contacts, frame.walls
    ids = atoms["id"].to_numpy()
    x, y, radius = atoms["x"].to_numpy(), atoms["y"].to_numpy(), atoms["radius"].to_numpy()
    r = np.hypot(x, y)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    if len(contacts):
        pairs = contact_branches(ids, contacts)
        i, j, dist = pairs.i, pairs.j, pairs.distance
        (fx, fy), (bx, by) = pairs.force.T, pairs.branch.T
        # from i's centre to the middle of the overlap, along -b (b = x_i - x_j)
        reach = (radius[i] - 0.5 * (radius[i] + radius[j] - dist)) / dist
        cx, cy = x[i] - reach * bx, y[i] - reach * by
        tz = cx * fy - cy * fx  # moment of the force on i
        # the force on the outer end is f where i is outside, -f where j is
        outer_is_i = r[i] > r[j]
        parts.append((np.minimum(r[i], r[j]), np.maximum(r[i], r[j]), np.where(outer_is_i, tz, -tz)))
    rings = walls["wall"].to_numpy() != Wall.BASE
    if rings.any():
        wl = walls[rings]
        p = rows_of(ids, wl["id"].to_numpy().astype(np.int64))
        c = np.hypot(wl["cx"].to_numpy(), wl["cy"].to_numpy())
        tz = snapshot.wall_torque[rings]  # moment of the ring's force on the particle
        inner = wl["wall"].to_numpy() == Wall.INNER
        # inner ring: the ring is the inner end and pushes the particle; outer ring: the
        # particle is the inner end and pushes the ring with -f
        parts.append((np.where(inner, c, r[p]), np.where(inner, r[p], c), np.where(inner, tz, -tz)))
    if not parts:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    lo, hi, torque = (np.concatenate(a) for a in zip(*parts))
    return lo, hi, torque


class CircleTorque(Reducer):
    """Per-snapshot torque through the circles of radii ``radii``, sampled over a shell.

    Parameters
    ----------
    scene : Scene
        For the particle inertia and diameter.
    radii : numpy.ndarray
        Circle radii [m] (in the run analysis :func:`circle_radii`, next to the bins' middles).
    half_width : float or numpy.ndarray, optional
        Shell half-width delta [m], one for all circles or one each; by default each
        circle's is :data:`SHELL_HALF_WIDTH` diameters, at most its distance to the nearer ring.

    Attributes
    ----------
    contact : list of numpy.ndarray
        Per snapshot, the shell mean of C (the crossing branch lines) [N m].
    base : list of numpy.ndarray
        Per snapshot, the shell mean of B: minus the floor and lid torque on
        the particles inside (0 in 2D) [N m].
    kin : list of numpy.ndarray
        Per snapshot, ``(n_circles, 8)`` shell sums :data:`KIN_SUMS`.
    """

    def __init__(self, scene: Scene, radii: np.ndarray, half_width: float | np.ndarray | None = None):
        self.radii = np.asarray(radii, dtype=float)
        if half_width is None:
            # each circle's own shell: no wider than its distance to the nearer ring
            room = np.minimum(self.radii - scene.inner_radius, scene.outer_radius - self.radii)
            delta = np.minimum(SHELL_HALF_WIDTH * scene.diameter, room)
        else:
            delta = np.broadcast_to(np.asarray(half_width, dtype=float), self.radii.shape).copy()
        if not (delta > 0).all():
            raise ValueError(f"shell half-width must be positive, got {half_width!r}")
        #: Shell half-width of each circle [m].
        self.delta = delta
        self.inertia_factor = INERTIA_FACTOR[scene.inertia]
        self.contact: list[np.ndarray] = []
        self.base: list[np.ndarray] = []
        self.kin: list[np.ndarray] = []

    def accumulate(self, snapshot: Snapshot) -> None:
        """Add one snapshot's contact, base and kinetic shell sums."""
        rho, delta = self.radii[None, :], self.delta[None, :]
        lo, hi, torque = branch_segments(snapshot)
        # the share of the shell that a branch line spans: H(rho - lo) - H(rho - hi), shell-averaged
        span = shell_step(rho - lo[:, None], delta) - shell_step(rho - hi[:, None], delta)
        self.contact.append(torque @ span)
        df = snapshot.particles
        x, y = df["x"].to_numpy(), df["y"].to_numpy()
        r = np.hypot(x, y)
        inside = shell_step(rho - r[:, None], delta)
        tz_base = df["tz_base"].to_numpy() if "tz_base" in df else np.zeros(r.size)
        self.base.append(-(tz_base @ inside))
        vx, vy = df["vx"].to_numpy(), df["vy"].to_numpy()
        v_r, v_t = (x * vx + y * vy) / r, (x * vy - y * vx) / r
        m, w = df["mass"].to_numpy(), df["omega"].to_numpy()
        inertia = self.inertia_factor * m * df["radius"].to_numpy() ** 2
        q = np.stack([m, m * v_t, m * r * v_r, m * r * v_r * v_t,
                      inertia, inertia * w, inertia * v_r, inertia * v_r * w], axis=1)
        density = (np.abs(rho - r[:, None]) < delta) / (2.0 * delta)
        self.kin.append(density.T @ q)

    def parts(self, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Contact, kinetic and base parts per snapshot (all, or the given indices), ``(n, n_circles)`` [N m].

        The kinetic part is the flux of the angular momentum relative to the
        shell's mean flow, ``sum m v_r r (v_t - u) + I v_r (omega - omega_bar)``
        per unit radius, with u and omega_bar the mass- and inertia-weighted
        means in the shell over the same snapshots (as
        :func:`~.fields.kinetic_stress` does): the mean flow carries no net
        angular momentum where no net mass crosses, and leaving it out takes
        its noise away.
        """
        pick = (lambda a: np.stack(a)) if rows is None else (lambda a: np.stack([a[i] for i in rows]))
        kin = pick(self.kin)
        k = dict(zip(KIN_SUMS, np.moveaxis(kin, -1, 0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.nan_to_num(k["m_vt"].sum(axis=0) / k["m"].sum(axis=0))
            w_bar = np.nan_to_num(k["i_w"].sum(axis=0) / k["i"].sum(axis=0))
        kinetic = k["m_r_vr_vt"] - u * k["m_r_vr"] + k["i_vr_w"] - w_bar * k["i_vr"]
        return {"contact": pick(self.contact), "kinetic": kinetic, "base": pick(self.base)}

    def torque(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Torque through each circle per snapshot, ``(n, n_circles)`` [N m]: contact + kinetic + base."""
        p = self.parts(rows)
        return p["contact"] + p["kinetic"] + p["base"]
