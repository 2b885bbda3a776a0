"""The validated scene: one run's parameters and everything that follows from them.

A :class:`Scene` is built from a fully validated parameter mapping (see
:mod:`shearcell.config`) and is the only input of packing and deck rendering.
Derived values (masses, collision time, time step) come from
:mod:`shearcell.contact`; nothing here retypes a formula. The scene names no
engine's rules: the values only an engine's adapter can derive (the restitution
it takes, LAMMPS's ring bands) are handed to :meth:`Scene.derived` by whoever
writes the record (:func:`shearcell.engines.derived`), so that the engines,
which read scenes, stand above this module and not beside it.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from collections.abc import Mapping
from typing import Any

from . import contact

#: Keys that only change the analysis of a run, not the simulation: changing
#: them re-bins the snapshots but never reruns the engine.
ANALYSIS_KEYS = ("transient", "transient_method", "n_bins", "weights", "thickness", "snapshot_stride",
                 "average_until", "cg_kernel", "cg_width")
#: The continuous size distributions (a width ``size_spread``, random placement only).
CONTINUOUS = ("uniform", "lognormal")
#: A lognormal distribution is cut at this many standard deviations of ln D.
LOGNORMAL_CUT = 2.0


def _phi(z: float) -> float:
    """The standard normal distribution function."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


#: The keys of accuracy on demand (simulation keys: they set how long the engine runs).
ACCURACY_KEYS = ("target_sigma_T", "target_torque", "min_time", "segment_time", "warmup")

@dataclass(frozen=True)
class Scene:
    """All parameters of one run (SI units); see the config schema for each key."""

    study: str
    name: str
    diameter: float
    density: float
    youngs_modulus: float
    poisson_ratio: float
    friction: float
    wall_friction_inner: float
    wall_friction_outer: float
    damping: float
    inner_radius: float
    gap: float
    omega: float
    solid_fraction: float
    packing: str
    agitation: float
    seed: int
    n_res: float
    time: float
    transient: float
    transient_method: str
    sample_interval: float
    n_bins: int
    weights: str
    thickness: float | None
    snapshot_stride: int
    average_until: float | None
    inertia: str
    size_distribution: str
    size_ratio: float
    small_fraction: float
    mode: str
    gravity: float
    floor_friction: float
    lid_height: float | None
    confine: bool
    engine: str = "lammps"
    # analysis only (the kernel coarse-graining); defaulted so that scenes built before them still load
    cg_kernel: str = "lucy"
    cg_width: float = 1.0
    # continuous size distributions; left out of the parameters and the hash for the others
    size_spread: float = 0.2
    # accuracy on demand (shearcell.accuracy); left out of the parameters and the hash without a target
    target_sigma_T: float | None = None
    target_torque: float | None = None
    min_time: float = 2.0
    segment_time: float = 1.0
    # the simulated time an adaptive run never judges nor averages; left out of the parameters where 0
    warmup: float = 0.0
    # pressure control (a servo on the outer ring); left out of the parameters and the hash under volume control
    control: str = "volume"
    pressure: float | None = None
    # analysis only, never a parameter: the outer ring's radius the analysis bins to under pressure
    # control (the servo wall's time mean, set by shearcell.runs when a run is opened)
    wall_radius: float | None = None

    # ---- geometry -------------------------------------------------------
    @property
    def radius(self) -> float:
        """Particle radius [m]."""
        return 0.5 * self.diameter

    @property
    def outer_radius(self) -> float:
        """Radius of the outer ring [m]: inner_radius + gap, or under pressure control :attr:`wall_radius` once set.

        Under pressure control the outer ring moves; the packing and the deck
        start it at inner_radius + gap, and the analysis bins to its time mean
        (:attr:`wall_radius`, set by :class:`shearcell.runs.Run`).
        """
        return self.inner_radius + self.gap if self.wall_radius is None else self.wall_radius

    # ---- pressure control ---------------------------------------------------
    @property
    def pressure_controlled(self) -> bool:
        """True when a servo moves the outer ring to hold :attr:`pressure` (``control: pressure``)."""
        return self.control == "pressure"

    #: Under pressure control the outer ring may grow to inner_radius + this many gaps (the deck's box).
    MAX_GAP_GROWTH = 2.0

    @property
    def max_outer_radius(self) -> float:
        """The largest outer radius the engine's box holds [m]: inner_radius + gap, or + 2 gap under pressure."""
        growth = self.MAX_GAP_GROWTH if self.pressure_controlled else 1.0
        return self.inner_radius + growth * self.gap

    @property
    def pressure_time(self) -> float:
        """The inertial time of the target pressure, t_P = d̄ sqrt(ρ₂ / (P h)) [s] (I = γ̇ t_P).

        The time a grain of the mix takes to move by its diameter under the
        pressure, the natural time of rearrangements at that pressure.
        """
        return self.mean_diameter * math.sqrt(self.grain_areal_density / (self.pressure * self.cell_thickness))

    @property
    def speed_ratio(self) -> float:
        """The ring's speed over the pressure's velocity scale, Ω R_in / sqrt(P h / ρ₂) = Ω R_in t_P / d̄ [-].

        Above some value the ring drives a granular gas whose own pressure
        exceeds the target at any density the cell allows, and the servo wall
        grows to its limit. On the test cell of tests/test_pressure.py
        (R = 5 d, H = 6 d, ±20 %) 20.3 held and 25.4 did not (docs/rheology.md).
        """
        return self.ring_speed * self.pressure_time / self.mean_diameter

    @property
    def wall_mass(self) -> float:
        """Mass of the servo wall [kg]: one layer of grains along the outer ring, (2π R_o / d̄) m̄.

        m̄ = ρ π E[d³] / 6 is the mean grain mass. Light enough to follow the
        packing, heavy enough that its own oscillation against the packing is
        slower than the grains' collisions.
        """
        r_out = self.inner_radius + self.gap
        return 2.0 * math.pi * r_out / self.mean_diameter * self.density * math.pi / 6.0 * self.diameter_moment(3)

    @property
    def wall_drag(self) -> float:
        """Drag coefficient on the servo wall's radial velocity [kg/s]: wall_mass / pressure_time.

        With the wall of one grain layer, the wall's slow mode against a loose
        packing has a frequency of about sqrt(4 d̄ / (π gap)) / t_P, so this drag
        gives it a damping ratio ½ sqrt(π gap / (4 d̄)), the same at every pressure:
        1.1 at gap 6 d, 1.7 at 15 d, 2 at 20 d (over-damped; it settles in about
        (π gap / 4 d̄) t_P). The wall's contacts damp its fast modes against a
        jammed packing.
        """
        return self.wall_mass / self.pressure_time

    @property
    def annulus_area(self) -> float:
        """Area of the gap between the rings [m^2]."""
        return math.pi * (self.outer_radius**2 - self.inner_radius**2)

    @property
    def continuous(self) -> bool:
        """True for a continuous size distribution (uniform, lognormal)."""
        return self.size_distribution in CONTINUOUS

    def diameter_moment(self, k: int) -> float:
        """E[D^k] over the size distribution [m^k] (a continuous one: its density, analytically).

        uniform on d (1 ± w): d^k ((1 + w)^(k+1) - (1 - w)^(k+1)) / (2 w (k + 1));
        lognormal with median d and log-sd s, cut at ±2 s:
        d^k exp(k² s²/2) (Φ(2 - k s) - Φ(-2 - k s)) / (Φ(2) - Φ(-2)).
        """
        d, w = self.diameter, self.size_spread
        if self.size_distribution == "uniform":
            return d**k * ((1 + w) ** (k + 1) - (1 - w) ** (k + 1)) / (2 * w * (k + 1))
        if self.size_distribution == "lognormal":
            cut = LOGNORMAL_CUT
            return d**k * math.exp(0.5 * (k * w) ** 2) * (_phi(cut - k * w) - _phi(-cut - k * w)) / (
                _phi(cut) - _phi(-cut))
        f = self.number_fraction_small
        return f * self.small_diameter**k + (1.0 - f) * self.diameter**k

    @property
    def diameter_range(self) -> tuple[float, float]:
        """Smallest and largest diameter the distribution holds [m]."""
        d, w = self.diameter, self.size_spread
        if self.size_distribution == "uniform":
            return d * (1 - w), d * (1 + w)
        if self.size_distribution == "lognormal":
            return d * math.exp(-LOGNORMAL_CUT * w), d * math.exp(LOGNORMAL_CUT * w)
        return min(self.small_diameter, d), d

    @property
    def small_diameter(self) -> float:
        """Diameter of the small particles [m] (= d when monodisperse; the smallest of a continuous mix)."""
        if self.continuous:
            return self.diameter_range[0]
        return self.diameter * (self.size_ratio if self.size_distribution == "bimodal" else 1.0)

    @property
    def number_fraction_small(self) -> float:
        """Number fraction of small particles (0 when monodisperse)."""
        return self.small_fraction if self.size_distribution == "bimodal" else 0.0

    @property
    def mean_diameter(self) -> float:
        """Number-mean particle diameter d̄ [m]: the length of the inertial number and of ``wall_bin``."""
        return self.diameter_moment(1)

    @property
    def grain_areal_density(self) -> float:
        """The grains' mass per disc area ρ₂ [kg/m²]: total mass over total projected area of the mix.

        Particles carry the mass of a sphere of :attr:`density` (``ρ π d³/6`` on a disc of ``π d²/4``):
        ρ₂ = (2/3) ρ E[d³] / E[d²], (2/3) ρ d for one size.
        """
        return 2.0 / 3.0 * self.density * self.diameter_moment(3) / self.diameter_moment(2)

    @property
    def mean_particle_area(self) -> float:
        """Mean projected particle area [m^2] over the size distribution."""
        return math.pi / 4.0 * self.diameter_moment(2)

    @property
    def monolayer(self) -> bool:
        """True for the quasi-2D cell (3D spheres on a floor under gravity)."""
        return self.mode == "monolayer"

    @property
    def lid(self) -> float:
        """Height of the lid above the floor [m] (mode monolayer; default 2 d)."""
        return 2.0 * self.diameter if self.lid_height is None else self.lid_height

    @property
    def cell_thickness(self) -> float:
        """Thickness h [m] that turns 2D stresses [N/m] into Pa (default: d)."""
        return self.diameter if self.thickness is None else self.thickness

    # ---- contact law ----------------------------------------------------
    @property
    def ring_speed(self) -> float:
        """Surface speed of the inner ring, Omega R [m/s]."""
        return self.omega * self.inner_radius

    @property
    def impact_speed(self) -> float:
        """Speed used for the collision time: the larger of ring speed and agitation [m/s]."""
        return max(self.ring_speed, self.agitation)

    def collision_time_at(self, speed: float) -> float:
        """Hertz collision time of two of the smallest particles at normal speed ``speed`` [s].

        t_c grows linearly with the radius, so the small particles of a bimodal
        mix set the time step.
        """
        return contact.hertz_collision_time(
            0.5 * self.small_diameter, self.density, self.youngs_modulus, self.poisson_ratio, speed
        )

    @property
    def collision_time(self) -> float:
        """Hertz collision time of two of the smallest particles at :attr:`impact_speed` [s]."""
        return self.collision_time_at(self.impact_speed)

    @property
    def timestep(self) -> float:
        """Integration time step, collision time / n_res (eq 3.1) [s]."""
        return self.collision_time / self.n_res

    @property
    def particle_mass(self) -> float:
        """Mass of one particle (a sphere) [kg]."""
        return float(contact.sphere_mass(self.radius, self.density))

    # ---- time stepping ----------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Number of time steps: :attr:`time` rounded up to a whole number of sampling intervals.

        With an accuracy target it is the budget in whole segments (:attr:`segment_every`), as many as
        fit in :attr:`time` (at least one): the budget is never exceeded.
        """
        if self.adaptive:
            return self.segment_every * max(1, int(math.floor(self.time / (self.segment_every * self.timestep)
                                                              + 1e-9)))
        return self.sample_every * max(1, int(math.ceil(self.time / (self.sample_every * self.timestep) - 0.01)))

    @property
    def torque_every(self) -> int:
        """Steps between the ring-torque samples the deck averages between snapshots.

        About one sample per collision time (n_res steps): on the trade-off
        cell, samples every 6, 12 and 24 steps gave the every-step mean ring
        torques within 2 % (its error: 12 %), while the per-particle torque
        variable costs 30-50 % of the engine's time if evaluated at every step
        (docs/statistics.md). It must divide the snapshot interval: the largest
        divisor of the requested interval (in steps) between n_res / 2 and n_res
        is taken, so that the snapshot times stay as requested; where none is,
        n_res itself, and :attr:`sample_every` is rounded to a multiple of it
        (by at most n_res / 2 steps). Snapshots closer than n_res steps are
        each sampled once.
        """
        target = max(1, int(math.floor(self.n_res + 0.5)))
        n = self._requested_sample_every
        if n <= target:  # snapshots at least once per collision time: a sample at each
            return n
        fits = [k for k in range(target, (target + 1) // 2 - 1, -1) if n % k == 0]
        return fits[0] if fits else target

    #: Width of the deck's radial chunks for the circle torque, in particle diameters.
    CIRCLE_CHUNK_DIAMETERS = 0.1

    @property
    def circle_chunk_width(self) -> float:
        """Width of the radial chunks in which the deck sums the particles' torques (``circle_torque.dat``) [m].

        A tenth of a diameter. The chunks' middles lie at ``inner_radius + k
        width`` (:attr:`circle_chunk_lo`), so the first layer of particles at
        the inner ring, whose centres sit half a diameter from it, falls on a
        chunk's middle, where the analysis weights the chunk
        (:func:`shearcell.analysis.circle.sampled_contact`); so does the small
        particles' layer where the size ratio is a multiple of 0.2, and the
        outer ring's where the gap is a whole number of widths (the standard
        cell). The circles and their shells' ends lie on chunk edges. A simulation
        parameter: it depends on the diameter only, not on the analysis's bins.
        """
        return self.CIRCLE_CHUNK_DIAMETERS * self.diameter

    @property
    def circle_chunk_lo(self) -> float:
        """Inner edge of the first chunk: half a chunk inside the inner ring [m]."""
        return self.inner_radius - 0.5 * self.circle_chunk_width

    @property
    def circle_chunks(self) -> int:
        """Number of radial chunks: from :attr:`circle_chunk_lo` to at least the outer ring's largest radius."""
        return max(2, math.ceil((self.max_outer_radius - self.circle_chunk_lo) / self.circle_chunk_width - 1e-9))

    @property
    def _requested_sample_every(self) -> int:
        return max(1, int(round(self.sample_interval / self.timestep)))

    @property
    def sample_every(self) -> int:
        """Steps between snapshots: the sampling interval in whole steps, a multiple of :attr:`torque_every`."""
        k = self.torque_every
        return k * max(1, int(round(self.sample_interval / (k * self.timestep))))

    @property
    def expected_particles(self) -> int:
        """Particles the target solid fraction puts in the annulus (before packing)."""
        return int(round(self.solid_fraction * self.annulus_area / self.mean_particle_area))

    @property
    def tardos_shear_rate(self) -> float:
        """Application shear rate Omega R / H (eq 2.16) [1/s]; under pressure control H to the wall's mean radius."""
        return self.ring_speed / (self.gap if self.wall_radius is None else self.wall_radius - self.inner_radius)

    # ---- accuracy on demand ------------------------------------------------
    @property
    def targets(self) -> dict[str, float]:
        """The accuracy targets set: observable (a timeseries.csv column) -> relative standard error."""
        return {k: v for k, v in (("sigma_T", self.target_sigma_T), ("torque_inner", self.target_torque))
                if v is not None}

    @property
    def adaptive(self) -> bool:
        """True when the run goes until its targets are met (in segments), False for a fixed :attr:`time`."""
        return bool(self.targets)

    @property
    def segment_every(self) -> int:
        """Steps per segment of an adaptive run: :attr:`segment_time` in whole snapshot intervals (at least one)."""
        return self.sample_every * max(1, int(round(self.segment_time / (self.sample_every * self.timestep))))

    @property
    def min_steps(self) -> int:
        """Steps an adaptive run makes before it may stop: :attr:`min_time`, rounded up to whole segments."""
        k = self.segment_every
        return min(self.n_steps, k * max(1, math.ceil(self.min_time / (k * self.timestep) - 0.01)))

    def analysed_step(self, step: int) -> bool:
        """Whether the analysis uses the snapshot of ``step``: in an adaptive run, not at a segment end.

        The snapshot at a segment end is written again by the segment resumed
        there, with ring forces an uninterrupted run would not have, and the
        decision at that end must not depend on which of the two it sees
        (:mod:`shearcell.accuracy`). Every adaptive run ends at a segment end
        (its budget is whole segments). A fixed-time run uses every step.
        """
        return not self.adaptive or step == 0 or step % self.segment_every != 0

    # ---- identity ---------------------------------------------------------
    def parameters(self) -> dict[str, Any]:
        """All parameters (no study or run name); without a target, none of the accuracy keys.

        A fixed-time run keeps the parameters, and so the hash, it had before
        the accuracy keys existed; a volume-controlled one, before ``control``
        and ``pressure``.
        """
        d = asdict(self)
        d.pop("study")
        d.pop("name")
        d.pop("wall_radius")
        if not self.pressure_controlled:
            d.pop("control")
            d.pop("pressure")
        if not self.adaptive:
            for k in ACCURACY_KEYS:
                d.pop(k)
        elif not self.warmup:
            d.pop("warmup")  # the runs of before the key keep their hash
        if not self.continuous:
            d.pop("size_spread")
        return d

    def simulation_parameters(self) -> dict[str, Any]:
        """The parameters that define the engine run (all but :data:`ANALYSIS_KEYS`)."""
        return {k: v for k, v in self.parameters().items() if k not in ANALYSIS_KEYS}

    def analysis_parameters(self) -> dict[str, Any]:
        """The parameters of the analysis only (:data:`ANALYSIS_KEYS`)."""
        return {k: getattr(self, k) for k in ANALYSIS_KEYS}

    @property
    def hash(self) -> str:
        """Stable 12-hex-digit hash of the simulation parameters (signac-style run id)."""
        blob = json.dumps(self.simulation_parameters(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    #: The profiles' samples come every this many ring-torque samples at most (:attr:`profile_every`).
    PROFILE_STRIDE = 5

    @property
    def profile_every(self) -> int:
        """Steps between the samples of the deck's time-averaged radial profiles (``profiles.dat``).

        A multiple of :attr:`torque_every` that divides :attr:`sample_every`
        (``fix ave/chunk`` needs it): the largest divisor of the torque samples
        per snapshot interval not above :data:`PROFILE_STRIDE`, so that the
        profiles take at least one sample per 5 collision times. A sample
        evaluates a dozen atom-style formulas for every particle, about ten
        steps' work for the standard cell: one per collision time cost 83 % of
        the loop, one per three 29 % and one per five 17 % (docs/benchmarks.md),
        while samples of a dense flow a few collision times apart are still far
        closer than the snapshots. A count of samples with no divisor from 2
        to 5 (7, 11, 13, ...) is sampled at every torque sample.
        """
        repeat = self.sample_every // self.torque_every
        return self.torque_every * max(k for k in range(1, min(repeat, self.PROFILE_STRIDE) + 1) if repeat % k == 0)

    def derived(self, engine: Mapping[str, float | int]) -> dict[str, float | int]:
        """Values that follow from the parameters, stored beside them in scene.json.

        Parameters
        ----------
        engine : mapping
            The values the scene's engine derives (:func:`shearcell.engines.derived`):
            ``restitution``, the coefficient the engine takes for the Tsuji damping
            scale (LAMMPS maps it back with Tsuji's fit, LIGGGHTS's Hertz dashpot
            needs another e for the same damping, :mod:`shearcell.contact`), and the
            adapter's own (LAMMPS's ring bands), recorded after the scene's.

        Returns
        -------
        dict
            Name -> value, in the order scene.json lists them.
        """
        return {
            "radius": self.radius,
            "outer_radius": self.outer_radius,
            "annulus_area": self.annulus_area,
            "cell_thickness": self.cell_thickness,
            "particle_mass": self.particle_mass,
            "ring_speed": self.ring_speed,
            "impact_speed": self.impact_speed,
            "collision_time": self.collision_time,
            "timestep": self.timestep,
            "restitution": engine["restitution"],
            "n_steps": self.n_steps,
            **({"segment_every": self.segment_every, "min_steps": self.min_steps} if self.adaptive else {}),
            "sample_every": self.sample_every,
            "torque_every": self.torque_every,
            "circle_chunks": self.circle_chunks,
            "profile_every": self.profile_every,
            "tardos_shear_rate": self.tardos_shear_rate,
            "small_diameter": self.small_diameter,
            "lid": self.lid,
            **({"max_outer_radius": self.max_outer_radius, "pressure_time": self.pressure_time,
                "wall_mass": self.wall_mass, "wall_drag": self.wall_drag, "speed_ratio": self.speed_ratio}
               if self.pressure_controlled else {}),
            **{k: v for k, v in engine.items() if k != "restitution"},
        }

    def to_json(self, engine: Mapping[str, float | int]) -> dict[str, Any]:
        """The record written to ``scene.json`` (simulation parameters only); ``engine`` as in :meth:`derived`."""
        return {
            "study": self.study,
            "name": self.name,
            "hash": self.hash,
            "parameters": self.simulation_parameters(),
            "derived": self.derived(engine),
        }

    @classmethod
    def from_json(cls, record: dict[str, Any], analysis: dict[str, Any]) -> "Scene":
        """Rebuild a scene from a ``scene.json`` record and the analysis parameters."""
        return cls(study=record["study"], name=record["name"], **{**record["parameters"], **analysis})
