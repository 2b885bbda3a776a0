"""Rendering a scene into an engine deck and data file: the only place where values become deck text.

A deck is a program (LAMMPS has a ``shell`` command), so nothing from the
config reaches it unchecked: every value goes through :mod:`shearcell.safe`.
The templates ship with the package (:mod:`shearcell.resources`); what differs
per engine (template, atom types, densities, extra values) comes from its
adapter (:mod:`shearcell.engines`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from . import atomic, contact, engines, lock, rundir
from ._version import __version__
from .packing import Packing, initial_velocities, pack
from .resources import read_text
from .layout import CIRCLE, PROFILE_ATOMS, PROFILES, TORQUE
from .engines.resume import PART, RESUMED
from .safe import DeckError, choice, identifier, number  # noqa: F401 (DeckError: part of this API)
from .scene import Scene

#: Neighbour skin as a fraction of the particle diameter.
SKIN_FRACTION = 0.2
#: Progress lines per run.
THERMO_LINES = 100
#: Restart files per run.
RESTARTS = 10


#: What a deck writes besides progress lines: everything the stress tables
#: need; positions and velocities only; nothing (the bare-physics reference).
OUTPUTS = ("stress", "motion", "none")


def deck_values(scene: Scene, outputs: str = "stress", resume: bool = False) -> dict[str, Any]:
    """Every template variable of a scene, checked and formatted.

    Parameters
    ----------
    scene : Scene
        The run to render.
    outputs : {"stress", "motion", "none"}
        ``stress``: per-atom stress, torque and ring contacts in the atom dump,
        plus the pair-contact dump (what the tables need); ``motion``: an atom
        dump of positions and velocities only; ``none``: no dump at all.
    """
    n = {
        "inner_radius": scene.inner_radius,
        "outer_radius": scene.outer_radius,
        "omega": scene.omega,
        "youngs_modulus": scene.youngs_modulus,
        "poisson_ratio": scene.poisson_ratio,
        "restitution": _adapter(scene).restitution(scene.damping),
        "damping": scene.damping,
        "friction": scene.friction,
        "wall_friction_inner": scene.wall_friction_inner,
        "wall_friction_outer": scene.wall_friction_outer,
        "timestep": scene.timestep,
        "collision_time": scene.collision_time,
        "n_res": scene.n_res,
        "n_steps": scene.n_steps,
        "time": scene.time,
        "sample_every": scene.sample_every,
        "sample_interval": scene.sample_interval,
        "torque_every": scene.torque_every,
        "torque_repeat": scene.sample_every // scene.torque_every,
        "profile_every": scene.profile_every,
        "profile_repeat": scene.sample_every // scene.profile_every,
        "circle_chunks": scene.circle_chunks,
        "circle_chunk_lo": scene.circle_chunk_lo,
        "circle_chunk_hi": scene.circle_chunk_lo + scene.circle_chunks * scene.circle_chunk_width,
        "thermo_every": max(1, scene.n_steps // THERMO_LINES),
        "skin": SKIN_FRACTION * scene.diameter,
        # an adaptive run resumes at every segment end, so its restart files come exactly there
        "restart_every": (scene.segment_every if scene.adaptive
                          else scene.sample_every * max(1, -(-scene.n_steps // (RESTARTS * scene.sample_every)))),
    }
    values: dict[str, Any] = {k: number(v, k) for k, v in n.items()}
    # the study and run names are not rendered (identical scenes give identical
    # decks, which a copied run relies on), but a scene with unsafe ones is refused here too
    identifier(scene.study, "study")
    identifier(scene.name, "name")
    values["hash"] = identifier(scene.hash, "hash")
    values["version"] = identifier(__version__, "version")
    values["inertia"] = choice(scene.inertia, "inertia", ("sphere", "disc"))
    values["outputs"] = choice(outputs, "outputs", OUTPUTS)
    values["resume"] = bool(resume)
    # an adaptive run goes in segments: the runner names each one's last step (-var n_until)
    values["segmented"] = scene.adaptive
    values["monolayer"] = choice(scene.mode, "mode", ("planar", "monolayer")) == "monolayer"
    # pressure control: a servo wall (an atom of its own) moves the outer ring
    values["pressure"] = choice(scene.control, "control", ("volume", "pressure")) == "pressure"
    values["grains"] = "grains" if values["pressure"] else "all"
    if values["pressure"]:
        values.update({k: number(getattr(scene, k), k) for k in ("pressure", "cell_thickness", "wall_mass",
                                                                  "wall_drag", "max_outer_radius")})
    values["confine"] = values["monolayer"] and bool(scene.confine)
    if values["monolayer"]:
        values.update({k: number(v, k) for k, v in (("floor_friction", scene.floor_friction),
                                                      ("lid", scene.lid), ("gravity", scene.gravity))})
    values.update(_adapter(scene).deck_values(scene, values["monolayer"]))
    # the sampled ring torques: inner, outer and (monolayer) floor and lid
    # together as one "wall_base" column; the file a resumed run writes is kept
    # apart until shearcell.engines.resume joins them
    values["torque_walls"] = ["wall_in", "wall_out"] + (["wall_base"] if values["monolayer"] else [])
    values["torque_file"] = TORQUE + (RESUMED if resume else "") + PART
    # the contact torque moments in radial chunks, on the ring torques' steps (where the engine can)
    values["circle_file"] = None if _adapter(scene).no_circle_sums else CIRCLE + (RESUMED if resume else "") + PART
    # time-averaged radial profiles in the same chunks (true 2D; where the engine has chunks)
    values["profile_file"] = (None if _adapter(scene).no_circle_sums or values["monolayer"]
                              else PROFILES + (RESUMED if resume else "") + PART)
    # or per particle, where the engine has no chunks (shearcell bins them as it reads the run)
    values["profile_atoms_file"] = (PROFILE_ATOMS + (RESUMED if resume else "") + PART
                                    if _adapter(scene).per_atom_profiles and not values["monolayer"] else None)
    return values


def render_deck(scene: Scene, outputs: str = "stress", resume: bool = False) -> str:
    """The deck text for ``scene`` on its engine."""
    adapter = _adapter(scene)
    env = jinja2.Environment(undefined=jinja2.StrictUndefined, keep_trailing_newline=True, autoescape=False)
    template = env.from_string(read_text("templates", adapter.template))
    return template.render(**deck_values(scene, outputs, resume))


def _adapter(scene: Scene) -> engines.Engine:
    """The scene's engine adapter (an engine name outside the allowed set is a DeckError)."""
    return engines.get(choice(scene.engine, "engine", tuple(engines.ENGINES)))


def resting_heights(scene: Scene, radius: np.ndarray) -> np.ndarray:
    """Initial z of each centre [m]: 0 in 2D; resting on the floor under gravity in the monolayer mode."""
    if not scene.monolayer:
        return np.zeros(np.shape(radius))
    return radius - contact.resting_overlap(radius, scene.density, scene.youngs_modulus,
                                            scene.poisson_ratio, scene.gravity)


def render_data(scene: Scene, packing: Packing, velocities: np.ndarray) -> str:
    """The data file (atom_style sphere / granular) with positions and initial velocities."""
    margin = 2.0 * scene.diameter
    half = scene.max_outer_radius + margin
    lines = [
        f"shearcell packing for scene {identifier(scene.hash, 'hash')}: {packing.n} particles, {scene.packing}"
        + (f" spacing {number(packing.spacing, 'spacing')} m, " if math.isfinite(packing.spacing) else ", ")
        + f"{scene.size_distribution}, "
        f"solid fraction {number(packing.solid_fraction, 'solid_fraction')}",
        "",
        f"{packing.n} atoms",
        f"{_adapter(scene).atom_types(scene)} atom types",
        f"{number(-half, 'xlo')} {number(half, 'xhi')} xlo xhi",
        f"{number(-half, 'ylo')} {number(half, 'yhi')} ylo yhi",
        (f"{number(-0.5 * scene.diameter, 'zlo')} {number(scene.lid + 0.5 * scene.diameter, 'zhi')} zlo zhi"
         if scene.monolayer else f"{number(-scene.radius, 'zlo')} {number(scene.radius, 'zhi')} zlo zhi"),
        "",
        "Atoms # sphere",
        "",
    ]
    z = resting_heights(scene, packing.radius)
    adapter = _adapter(scene)
    for i, (x, y, r, zi) in enumerate(zip(packing.x, packing.y, packing.radius, z), start=1):
        rho = number(adapter.data_density(scene, float(r)), "density")
        lines.append(f"{i} 1 {number(2.0 * r, 'diameter')} {rho} {number(x, 'x')} {number(y, 'y')} {number(zi, 'z')}")
    lines += ["", "Velocities", ""]
    for i, (vx, vy) in enumerate(velocities, start=1):
        lines.append(f"{i} {number(vx, 'vx')} {number(vy, 'vy')} 0 0 0 0")
    return "\n".join(lines) + "\n"


def write_run_inputs(scene: Scene, deck_path: Path, data_path: Path, scene_path: Path,
                     outputs: str = "stress", resume_path: Path | None = None) -> Packing:
    """Pack the scene and write its deck, data file and ``scene.json`` (each atomically).

    ``scene.json`` records the SHA-256 of each file written under ``rendered``
    (by file name), which the runner checks before the engine starts.

    ``outputs`` is passed to :func:`render_deck`; with ``resume_path`` the
    deck that resumes the run from a restart file is written there too.

    The run directory's lock (:mod:`shearcell.lock`) is held while writing: a
    run that another invocation is simulating is not re-rendered under it.

    Returns
    -------
    Packing
        The placement written, with its achieved solid fraction.

    Raises
    ------
    shearcell.lock.RunLocked
        If another process simulates (or renders) the run: one line naming it.
    """
    packing = pack(scene)
    velocities = initial_velocities(packing.n, scene.agitation, scene.seed)
    for p in (deck_path, data_path, scene_path):
        Path(p).parent.mkdir(parents=True, exist_ok=True)
    # never under a simulation that is running on these inputs (another invocation's)
    with lock.run_lock(Path(deck_path).parent):
        _write_inputs(scene, packing, velocities, Path(deck_path), Path(data_path), Path(scene_path), outputs,
                      resume_path)
    return packing


def _write_inputs(scene: Scene, packing: Packing, velocities: np.ndarray, deck_path: Path, data_path: Path,
                  scene_path: Path, outputs: str, resume_path: Path | None) -> None:
    record = scene.to_json(engines.derived(scene))
    record["packing"] = {"n_particles": packing.n,
                         "spacing": packing.spacing if math.isfinite(packing.spacing) else None,
                         "solid_fraction": packing.solid_fraction}
    atomic.write_text(data_path, render_data(scene, packing, velocities))
    atomic.write_text(deck_path, render_deck(scene, outputs))
    if resume_path is not None:
        atomic.write_text(resume_path, render_deck(scene, outputs, resume=True))
    # the files as written, so that the runner can refuse one edited since
    # (scene.json comes last: a render killed halfway leaves no record to trust)
    record["rendered"] = {Path(p).name: atomic.sha256(p)
                          for p in (deck_path, resume_path, data_path) if p is not None}
    rundir.write_scene(scene_path, record)
