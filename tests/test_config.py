"""Bad input fails at start-up with one line naming the key and what is allowed."""

import copy

import pytest
import yaml

from shearcell import config as sc_config
from shearcell.config import ConfigError

from conftest import ROOT

BASE = yaml.safe_load((ROOT / "config.yaml").read_text())


def _with(path, value):
    cfg = copy.deepcopy(BASE)
    node = cfg
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return cfg


CASES = [
    # (config path, value, text the message must contain)
    (("scene", "diameter"), "10mm", "scene.diameter"),
    (("scene", "diameter"), -0.01, "scene.diameter"),
    (("scene", "gap"), 0, "scene.gap"),
    (("scene", "gap"), 0.02, "scene.gap"),                    # < 3 d
    (("scene", "n_bins"), 2.5, "scene.n_bins"),
    (("studies", "solid_fraction", "vary"), {"solid_fraction": [0.89]}, "scene.solid_fraction"),  # > packing limit
    (("scene", "solid_fraction"), 0.95, "scene.solid_fraction"),
    (("scene", "packing"), "hexagonal", "scene.packing"),
    (("scene", "colour"), "red", "scene.colour"),             # unknown key
    (("scene", "time"), True, "scene.time"),
    (("scene", "transient_method"), "eyeball", "scene.transient_method"),
    (("studies", "sf", "scene"), {"transient": 50, "transient_method": "fixed"}, "transient"),
    (("scene", "sample_interval"), 30.0, "sample_interval"),  # > half of time (40 s)
    (("scene", "time"), 1.0e5, "scene.time"),                   # > 2^31 steps
    (("scene", "seed"), "1\nshell rm -rf /", "scene.seed"),
    (("engine",), "gromacs", "engine"),
    (("engine",), "lammps; shell ls", "engine"),
    (("studies",), {}, "studies"),
    (("studies", "bad name"), {}, "studies"),
    (("studies", "x\nshell ls"), {}, "studies"),
    (("studies", "sf", "runs"), [{"name": "a\nshell ls"}], "studies.sf.runs[0].name"),
    (("studies", "sf", "runs"), [{"name": "a;b"}], "studies.sf.runs[0].name"),
    (("studies", "sf", "runs"), [{"name": "shell rm"}], "studies.sf.runs[0].name"),
    (("studies", "sf", "runs"), [{"omega": -1}], "studies.sf.runs[0].omega"),
    (("studies", "sf", "vary"), {"friction": ["high"]}, "studies.sf.vary.friction"),
    (("studies", "sf", "vary"), {"speed": [1]}, "studies.sf.vary.speed"),
    (("studies", "sf", "scene"), {"inertia": "cube"}, "studies.sf.scene.inertia"),
    (("scene", "size_distribution"), "bimodal", "scene.packing"),             # needs random packing
    (("scene", "size_ratio"), 1.2, "scene.size_ratio"),
    (("scene", "small_fraction"), 0, "scene.small_fraction"),
    (("scene", "mode"), "3d", "scene.mode"),
    (("scene", "confine"), True, "scene.confine"),                            # planar mode
    (("scene", "confine"), "yes", "scene.confine"),
    (("studies", "sf", "scene"), {"mode": "monolayer", "lid_height": 0.005}, "scene.lid_height"),
    (("studies", "sf", "scene"), {"mode": "monolayer", "inertia": "disc"}, "scene.inertia"),
    (("studies", "sf"), {"engine": "liggghts", "scene": {"inertia": "sphere"}}, "scene.inertia"),  # explicit
    (("studies", "sf", "scene"), {"packing": "random", "solid_fraction": 0.84}, "scene.solid_fraction"),
    (("scene", "snapshot_stride"), 0, "scene.snapshot_stride"),
    (("studies", "sf", "scene"), {"transient_method": "fixed", "average_until": 1.5}, "scene.average_until"),
    (("studies", "sf", "scene"), {"snapshot_stride": 500}, "snapshot_stride"),
    (("studies", "sf", "tradeoff_reference"), "a b", "studies.sf.tradeoff_reference"),
    (("studies", "sf", "replicas"), 0, "studies.sf.replicas"),
    (("studies", "sf", "replicas"), 2.5, "studies.sf.replicas"),
    (("studies", "sf", "scene"), {"seed": 2147483647}, "studies.sf.replicas"),   # with replicas below
    (("studies", "sf", "thesis_figures"), {"sigma_T": "4.5; shell"}, "studies.sf.thesis_figures.sigma_T"),
]


def _case_config(path, value):
    cfg = _with(path, value)
    if path[-1] == "scene" and value.get("seed") == 2147483647:
        cfg["studies"]["sf"]["replicas"] = 2  # the second replica's seed would overflow
    return cfg


@pytest.mark.parametrize("path,value,key", CASES, ids=[".".join(map(str, c[0])) + "=" + repr(c[1])[:20] for c in CASES])
def test_malformed_config_gives_one_line_naming_the_key(path, value, key):
    with pytest.raises(ConfigError) as info:
        sc_config.expand(_case_config(path, value))
    msg = str(info.value)
    assert "\n" not in msg
    assert key in msg
    assert "allowed" in msg or "required" in msg


def test_default_config_expands_to_the_thesis_study():
    studies = sc_config.expand(BASE)
    assert [s.name for s in studies["solid_fraction"]] == ["alpha0.73", "alpha0.77", "alpha0.81"]
    hashes = {s.hash for s in studies["solid_fraction"]}
    assert len(hashes) == 3
    again = sc_config.expand(copy.deepcopy(BASE))
    assert [s.hash for s in again["solid_fraction"]] == [s.hash for s in studies["solid_fraction"]]


def test_grid_and_runs():
    cfg = _with(("studies",), {"g": {"vary": {"friction": [0.2, 0.4], "omega": [1, 10]},
                                     "runs": [{"name": "slow", "omega": 0.5}]}})
    names = [s.name for s in sc_config.expand(cfg)["g"]]
    assert names == ["mu0.2_omega1", "mu0.2_omega10", "mu0.4_omega1", "mu0.4_omega10", "slow"]


def test_replicas_are_runs_with_the_next_seeds():
    cfg = _with(("studies",), {"g": {"replicas": 3, "scene": {"seed": 7},
                                     "runs": [{"name": "a", "omega": 1}, {"name": "b", "omega": 2, "seed": 40}]}})
    scenes = sc_config.expand(cfg)["g"]
    assert [(s.name, s.seed, s.omega) for s in scenes] == [
        ("a", 7, 1), ("a_r2", 8, 1), ("a_r3", 9, 1), ("b", 40, 2), ("b_r2", 41, 2), ("b_r3", 42, 2)]
    assert len({s.hash for s in scenes}) == 6  # six simulations
    assert sc_config.replica_groups(cfg, "g") == {"a": ["a", "a_r2", "a_r3"], "b": ["b", "b_r2", "b_r3"]}
    assert sc_config.overrides(cfg, "g")["a_r2"] == {"omega": 1, "seed": 8}
    # one replica (the default) leaves the study as written
    single = _with(("studies",), {"g": {"runs": [{"name": "a"}]}})
    assert sc_config.replica_groups(single, "g") == {"a": ["a"]}
    assert [s.seed for s in sc_config.expand(single)["g"]] == [BASE["scene"].get("seed", 1)]


def test_duplicate_run_names_rejected():
    cfg = _with(("studies",), {"g": {"runs": [{"omega": 1}, {"omega": 1}]}})
    with pytest.raises(ConfigError, match="appears twice"):
        sc_config.expand(cfg)


def test_every_scene_key_is_documented():
    schema = sc_config.load_schema()
    for key, sub in schema["properties"]["scene"]["properties"].items():
        assert sub.get("description"), key
        assert "default" in sub, key
    # docs/configuration.md is generated from the schema (shearcell.docgen; its
    # staleness is tested in test_docs.py): the generator must list every key
    from shearcell import docgen
    reference = docgen.configuration_md(schema)
    for key in list(schema["properties"]["scene"]["properties"]) + ["engine", "results", "scene", "studies"]:
        assert f"| `{key}` |" in reference, f"docs/configuration.md does not document {key}"
    study = schema["properties"]["studies"]["additionalProperties"]["properties"]
    for key, sub in study.items():
        assert sub.get("description"), key
        assert f"| `{key}` |" in reference, f"docs/configuration.md does not document the study key {key}"


def test_generated_run_names_are_checked_at_start():
    cfg = _with(("studies",), {"g": {"vary": {"youngs_modulus": [6.0e8]}}})  # youngs_modulus6e+08
    with pytest.raises(ConfigError, match="run name"):
        sc_config.expand(cfg)


def test_study_files_expand_and_the_quick_thesis_matches_the_full_one():
    for path in sorted((ROOT / "studies").glob("*.yaml")):
        if "studies" in yaml.safe_load(path.read_text()):
            assert sc_config.load(path), path
    full = yaml.safe_load((ROOT / "studies" / "thesis.yaml").read_text())
    quick = yaml.safe_load((ROOT / "studies" / "thesis_quick.yaml").read_text())
    assert quick["studies"] == full["studies"]
    assert {k: v for k, v in quick["scene"].items() if k != "time"} == \
        {k: v for k, v in full["scene"].items() if k != "time"}
    assert full["scene"]["time"] == 10 and quick["scene"]["time"] < 10
    scenes = sc_config.expand(full)
    assert set(scenes) == {"initial_packing", "solid_fraction", "friction", "size_distribution", "quasi_2d",
                           "shear_rate"}
    omegas = {s.omega for s in scenes["shear_rate"]}
    assert max(omegas) / min(omegas) >= 100  # two decades
    shared, linked = sc_config.reused_simulations(scenes)
    # the standard case recurs across studies: each later study links it, none shares across studies
    assert shared == {}
    assert linked[("friction", "mu0.8")] == ("solid_fraction", "alpha0.81")
    assert linked[("quasi_2d", "planar")] == ("size_distribution", "bimodal")
    assert sum(len(v) for v in scenes.values()) - len(linked) == 22  # simulations


def test_reused_simulations_share_within_a_study_and_link_across():
    """The first of identical runs is simulated; a later one of its study shares it, the first of a
    later study links it and that study's others share the linked one: no shared.json leaves its study."""
    def runs(study, *specs):
        return [sc_config.scene_from(study, name, {"omega": omega}) for name, omega in specs]
    studies = {"a": runs("a", ("x", 10), ("y", 20), ("x2", 10)),
               "b": runs("b", ("p", 20), ("q", 20), ("r", 30)),
               "c": runs("c", ("s", 10))}
    shared, linked = sc_config.reused_simulations(studies)
    assert shared == {("a", "x2"): ("a", "x"), ("b", "q"): ("b", "p")}
    assert linked == {("b", "p"): ("a", "y"), ("c", "s"): ("a", "x")}
    assert all(k[0] == v[0] for k, v in shared.items()) and all(k[0] != v[0] for k, v in linked.items())
    # analysis keys do not make a scene another simulation
    binned = sc_config.scene_from("c", "t", {"omega": 10, "n_bins": 7})
    assert sc_config.reused_simulations({"a": studies["a"], "c": [binned]})[1] == {("c", "t"): ("a", "x")}


def test_describe_names_what_the_runs_share():
    a = sc_config.scene_from("s", "a", {"solid_fraction": 0.77, "omega": 10})
    b = sc_config.scene_from("s", "b", {"solid_fraction": 0.81, "omega": 10})
    both = sc_config.describe([a, b])
    assert "alpha" not in both and "Omega = 10 rad/s" in both  # the varied key is the legend's
    assert sc_config.describe([a]).startswith("alpha = 0.77, mu = ")
    assert "confined" not in sc_config.describe([a]) and "False" not in sc_config.describe([a])
    c = sc_config.scene_from("s", "c", {"mode": "monolayer", "confine": True, "inertia": "sphere"})
    assert "monolayer, confined" in sc_config.describe([c])
    # with accuracy targets the time is a budget, not what each run simulates
    d = sc_config.scene_from("s", "d", {"time": 40, "target_sigma_T": 0.1, "min_time": 4, "segment_time": 1})
    assert "at most 40 s (accuracy targets)" in sc_config.describe([d]) and ", 40 s," not in sc_config.describe([d])
    assert ", 10 s, " in sc_config.describe([a])


def test_the_accuracy_overlay_makes_every_thesis_run_adaptive_in_its_own_folder():
    from snakemake.utils import update_config

    full = yaml.safe_load((ROOT / "studies" / "thesis.yaml").read_text())
    update_config(full, yaml.safe_load((ROOT / "studies" / "accuracy.yaml").read_text()))
    assert full["results"] != "results" and full["scene"]["solid_fraction"] == 0.81  # merged key by key
    scenes = [s for runs in sc_config.expand(full).values() for s in runs]
    assert len(scenes) > 20 and all(s.adaptive and s.targets == {"sigma_T": 0.1, "torque_inner": 0.05}
                                    for s in scenes)



SCENE_KEYS = ", ".join(sc_config.load_schema()["properties"]["scene"]["properties"])


def _message(cfg):
    with pytest.raises(ConfigError) as info:
        sc_config.expand(cfg)
    return str(info.value)


def test_an_unknown_key_gets_a_did_you_mean_hint():
    msg = _message({"studies": {"s": {"vary": {"solid_fractoin": [0.7]}}}})
    assert msg == ("config key studies.s.vary.solid_fractoin: unknown key 'solid_fractoin' "
                   f"(did you mean `solid_fraction`?); allowed keys: {SCENE_KEYS}")
    assert _message({"resluts": "x", "studies": {"s": {}}}) == (
        "config key resluts: unknown key 'resluts' (did you mean `results`?); "
        "allowed keys: engine, results, idle_cores, scene, studies")
    # nothing close: no hint; several unknown keys: each close one named
    assert _message({"scene": {"xyzzy": 1}, "studies": {"s": {}}}) == (
        f"config key scene.xyzzy: unknown key 'xyzzy'; allowed keys: {SCENE_KEYS}")
    assert _message({"scene": {"xyzzy": 1, "omgea": 2}, "studies": {"s": {}}}) == (
        "config key scene.omgea: unknown keys 'omgea', 'xyzzy' (did you mean `omega` for 'omgea'?); "
        f"allowed keys: {SCENE_KEYS}")


def test_an_enum_names_its_values_not_its_type():
    assert _message({"engine": "gromacs", "studies": {"s": {}}}) == (
        "config key engine: 'gromacs' is not allowed; allowed: one of lammps, liggghts")
    assert _message({"studies": {"s": {"scene": {"inertia": "cube"}}}}) == (
        "config key studies.s.scene.inertia: 'cube' is not allowed; allowed: one of sphere, disc, null")
    # without an enum the type is still named
    assert _message({"scene": {"friction": -1}, "studies": {"s": {}}}) == (
        "config key scene.friction: -1 is not allowed; allowed: number, >= 0, <= 10")


def test_a_boolean_given_as_a_word_on_the_command_line_says_how_to_write_it():
    # `snakemake --config idle_cores=false` hands over the string 'false' (Snakemake reads True and False only)
    assert _message({"idle_cores": "false", "studies": {"s": {}}}) == (
        "config key idle_cores: 'false' is not allowed; allowed: boolean "
        "(true or false in YAML; on the command line --config idle_cores=False)")
    assert _message({"idle_cores": "yes please", "studies": {"s": {}}}) == (
        "config key idle_cores: 'yes please' is not allowed; allowed: boolean")


def test_liggghts_takes_disc_inertia_unless_the_config_says_sphere():
    top = sc_config.expand({"engine": "liggghts", "studies": {"s": {}}})["s"][0]
    study = sc_config.expand({"studies": {"s": {"engine": "liggghts"}, "t": {}}})
    assert top.inertia == "disc" and study["s"][0].inertia == "disc"
    assert study["t"][0].engine == "lammps" and study["t"][0].inertia == "sphere"
    assert sc_config.scene_from("s", "r", {"engine": "liggghts"}).inertia == "disc"
    # 3D spheres in the monolayer mode keep sphere inertia on either engine
    mono = sc_config.expand({"engine": "liggghts", "studies": {"s": {"scene": {"mode": "monolayer"}}}})
    assert mono["s"][0].inertia == "sphere"
    # null is the same as leaving the key out
    assert sc_config.expand({"engine": "liggghts", "scene": {"inertia": None}, "studies": {"s": {}}})[
        "s"][0].inertia == "disc"
    refusal = ("config key studies.s run base: scene.inertia = sphere is not available with engine liggghts "
               "(its 2D nve/sphere integrates discs); allowed: disc")
    assert _message({"studies": {"s": {"engine": "liggghts", "scene": {"inertia": "sphere"}}}}) == refusal
    assert _message({"engine": "liggghts", "scene": {"inertia": "sphere"}, "studies": {"s": {}}}) == refusal


def test_lammps_runs_keep_their_scene_hash():
    """The engine-dependent inertia default gives LAMMPS sphere inertia, as before: the same hashes
    (taken before the default depended on the engine), so no finished run is simulated again."""
    default = sc_config.scene_from("s", "r", {})
    assert default.inertia == "sphere" and default.hash == "8f1a5633fbc7"
    assert default.hash == sc_config.scene_from("s", "r", {"inertia": "sphere"}).hash
    smoke = sc_config.load(ROOT / "studies" / "smoke.yaml")["smoke"]
    assert {s.name: s.hash for s in smoke}["alpha0.7"] == "f03895a95a18"
    assert all(s.inertia == "sphere" for s in smoke)
