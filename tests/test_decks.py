"""Deck rendering: required commands present, unused ones absent, bad values rejected."""

import math
import re

import numpy as np
import pytest

from shearcell import decks
from shearcell.decks import DeckError, render_deck

from conftest import make_scene

REQUIRED = [r"^units\s+si$", r"^dimension\s+2$", r"^atom_style\s+sphere$", r"^pair_style\s+granular$",
            r"hertz/material .* tangential mindlin NULL 1.0 \$\{mu\} damping tsuji",
            r"^region\s+inner cylinder z 0 0 \$\{R_in\} INF INF side out rotate v_theta",
            r"^fix\s+wall_in ring_in wall/gran/region granular .* region inner$",
            r"^fix\s+wall_out ring_out wall/gran/region granular .* region outer$",
            r"^fix\s+ring_f0 all store/force$", r"^variable\s+fx_ring atom fx-f_ring_f0\[1\]$",
            r"^fix\s+plane all enforce2d$", r"^compute\s+stress all stress/atom NULL pair",
            r"^dump\s+contacts all local", r"^thermo_style\s+custom step time ke cpuremain"]


def test_required_commands_present():
    deck = render_deck(make_scene())
    for pattern in REQUIRED:
        assert re.search(pattern, deck, re.M), pattern


def test_enforce2d_after_all_force_fixes():
    deck = render_deck(make_scene())
    assert deck.index("fix             plane all enforce2d") > deck.index("wall_out ring_out wall/gran/region")


@pytest.mark.parametrize("mode", ["planar", "monolayer"])
def test_ring_forces_come_from_the_force_stored_just_before_the_rings(mode):
    """LAMMPS: f - f_ring_f0 is the ring force only if every other x, y force is added before the store."""
    deck = render_deck(make_scene(mode=mode))
    fixes = re.findall(r"^fix\s+(\w+) ", deck, re.M)
    assert fixes.index("ring_f0") + 1 == fixes.index("wall_in") and fixes.index("wall_out") == fixes.index("wall_in") + 1
    for before in ("wall_base", "gravity") if mode == "monolayer" else ():
        assert fixes.index(before) < fixes.index("ring_f0"), before
    # after the rings only integration, z-only force changes, the band alarm and outputs
    assert set(fixes[fixes.index("wall_out") + 1:]) <= {"bands", "integrate", "plane", "confine", "ring_torque", "circle",
                                                        "p_cache", "profiles"}
    assert not re.search(r"^fix\s+wall_(in|out) .* contacts", deck, re.M)  # no ring contact arrays
    assert "v_fx_ring v_fy_ring" in deck and "f_wall_in[" not in deck


def test_time_step_and_values_come_from_the_scene():
    scene = make_scene(omega=5.0, friction=0.4)
    deck = render_deck(scene)
    dt = float(re.search(r"^variable dt\s+equal (\S+)", deck, re.M).group(1))
    assert math.isclose(dt, scene.timestep, rel_tol=1e-11)
    assert re.search(r"^variable mu\s+equal 0.4\b", deck, re.M)
    assert re.search(r"^variable omega\s+equal 5\b", deck, re.M)
    assert re.search(r"^variable e_rest\s+equal 0.78", deck, re.M)


def test_unused_pieces_absent():
    deck = render_deck(make_scene())
    for absent in ("gravity", "wall/gran ", "sphere disc", "shell", "zplane", "fix addforce", "python"):
        assert absent not in deck.replace("wall/gran/region", ""), absent
    lean = render_deck(make_scene(), outputs="motion")
    assert "stress/atom" not in lean and "pair/local" not in lean and "dump            contacts" not in lean
    assert "dump            atoms" in lean
    bare = render_deck(make_scene(), outputs="none")
    assert "dump" not in bare and "compute" not in bare and " contacts" not in bare
    assert "nve/sphere disc" in render_deck(make_scene(inertia="disc"))


def test_monolayer_renders_floor_lid_gravity_and_confinement_only_when_needed():
    planar = render_deck(make_scene())
    for absent in ("wall_base", "gravity", "setforce", "dimension       3", "omegax", "p12"):
        assert absent not in planar, absent
    mono = render_deck(make_scene(mode="monolayer", floor_friction=0.3, lid_height=0.025))
    for pattern in (r"^dimension\s+3$", r"^boundary\s+f f f$", r"^variable mu_base\s+equal 0.3\b",
                    r"^variable lid\s+equal 0.025\b", r"^variable g\s+equal 9.81\b",
                    r"^fix\s+wall_base all wall/gran granular .* \$\{mu_base\} damping tsuji zplane 0.0 \$\{lid\} contacts",
                    r"^fix\s+gravity all gravity \$\{g\} vector 0 0 -1$",
                    r"pair/local fx fy fz p1 p2 p3 p10 p11 p12", r"f_wall_base\[4\]"):
        assert re.search(pattern, mono, re.M), pattern
    assert "enforce2d" not in mono and "setforce" not in mono
    confined = render_deck(make_scene(mode="monolayer", confine=True))
    assert confined.index("fix             confine all setforce NULL NULL 0.0") > confined.index("fix             gravity")
    lean = render_deck(make_scene(mode="monolayer"), outputs="motion")
    assert "gravity" in lean and " contacts" not in lean and "vz omegax" in lean


def test_liggghts_monolayer_adds_a_floor_material_and_only_then():
    planar = render_deck(make_scene(engine="liggghts", inertia="disc"))
    assert "peratomtypepair 3 " in planar and "wall_floor" not in planar and "gravity" not in planar
    mono = render_deck(make_scene(engine="liggghts", mode="monolayer", confine=True))
    for pattern in (r"^dimension\s+3$", r"peratomtypepair 4 \$\{mu\} \$\{mu_in\} \$\{mu_out\} \$\{mu_base\} ",
                    r"^fix\s+wall_floor all wall/gran .* primitive type 4 zplane 0.0 store_force yes$",
                    r"^fix\s+wall_lid all wall/gran .* primitive type 4 zplane \$\{lid\} store_force yes$",
                    r"^fix\s+gravity all gravity \$\{g\} vector 0.0 0.0 -1.0$", r"f_force_wall_lid\[3\]",
                    r"^fix\s+confine all setforce NULL NULL 0.0$"):
        assert re.search(pattern, mono, re.M), pattern
    assert "enforce2d" not in mono
    for deck in (planar, mono):  # one format per dumped column
        fmt = re.search(r'^dump_modify\s+atoms format "([^"]+)"', deck, re.M).group(1).split()
        columns = re.search(r"^dump\s+atoms all custom \S+ atoms.dump.part (.+)$", deck, re.M).group(1).split()
        assert len(fmt) == len(columns)


def test_monolayer_data_file_rests_particles_on_the_floor():
    from shearcell import contact
    from shearcell.packing import pack
    scene = make_scene(mode="monolayer", solid_fraction=0.5)
    p = pack(scene)
    text = decks.render_data(scene, p, np.zeros((p.n, 2)))
    z = np.array([float(line.split()[6]) for line in text.split("Atoms # sphere")[1].split("Velocities")[0].split("\n") if line.strip()])
    depth = contact.resting_overlap(scene.radius, scene.density, scene.youngs_modulus, scene.poisson_ratio, 9.81)
    assert np.allclose(z, scene.radius - depth, rtol=1e-10) and 1e-8 < depth < 1e-5 * 100
    assert "-0.005 0.025 zlo zhi" in text


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "1; shell rm -rf /", True, None, "1e3"])
def test_bad_numbers_rejected(value):
    with pytest.raises(DeckError, match="deck value k"):
        decks.number(value, "k")


@pytest.mark.parametrize("name", ["a\nshell rm -rf ~", "x;y", "shell echo", "", "a b", "${x}"])
def test_injected_names_rejected(name):
    with pytest.raises(DeckError, match="deck value name"):
        render_deck(make_scene().__class__(**{**make_scene().__dict__, "name": name}))


def test_unknown_engine_and_inertia_rejected():
    base = make_scene().__dict__
    with pytest.raises(DeckError, match="engine"):
        render_deck(make_scene().__class__(**{**base, "engine": "lammps\nshell ls"}))
    with pytest.raises(DeckError, match="inertia"):
        render_deck(make_scene().__class__(**{**base, "inertia": "cube"}))


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_ring_torques_only_with_stress_output(engine):
    kw = {"engine": engine, "inertia": "disc" if engine == "liggghts" else "sphere"}
    deck = render_deck(make_scene(**kw))
    assert re.search(r"^variable n_torque\s+equal 12 ", deck, re.M) and re.search(r"^variable n_tq_rep\s+equal 375 ", deck, re.M)
    # LAMMPS sums each ring's torque over its band only, LIGGGHTS (no bands) over all atoms
    columns = ("c_ring_torque_wall_in c_ring_torque_wall_out" if engine == "lammps"
               else r"c_ring_torque\[1\] c_ring_torque\[2\]")
    assert re.search(r"^fix\s+ring_torque all ave/time \$\{n_torque\} \$\{n_tq_rep\} \$\{n_sample\} "
                     + columns + " file ring_torque.dat.part$", deck, re.M)
    if engine == "lammps":
        for wall, group in (("in", "ring_in"), ("out", "ring_out")):
            assert re.search(rf"^compute\s+ring_torque_wall_{wall} {group} reduce sum v_tz_wall_{wall}$", deck, re.M)
    # a resumed segment writes its own file (fix ave/time cannot append in LIGGGHTS)
    assert "file ring_torque.dat.resumed.part" in render_deck(make_scene(**kw), resume=True)
    mono = render_deck(make_scene(engine=engine, mode="monolayer"))
    last = "c_ring_torque_wall_base" if engine == "lammps" else r"c_ring_torque\[3\]"
    assert re.search(last + " file ring_torque.dat.part$", mono, re.M) and "v_tz_wall_base" in mono
    if engine == "lammps":  # the floor and lid touch every atom
        assert re.search(r"^compute\s+ring_torque_wall_base all reduce sum v_tz_wall_base$", mono, re.M)
    for outputs in ("motion", "none"):
        assert "ring_torque" not in render_deck(make_scene(**kw), outputs=outputs)
