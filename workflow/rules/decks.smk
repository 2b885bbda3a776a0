# Scene -> packing and deck: the rendered inputs of one engine run.


rule render_deck:
    input:
        # the deck template is part of the run's provenance: editing it re-renders
        template=workflow.source_path("../../decks/lammps.in.j2"),
    output:
        deck=f"{RESULTS}/{{study}}/{{run}}/deck.lmp",
        resume=f"{RESULTS}/{{study}}/{{run}}/resume.lmp",
        data=f"{RESULTS}/{{study}}/{{run}}/atoms.data",
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
    params:
        scene=simulation_params,
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/render_deck.log",
    script:
        "../../scripts/render_deck.py"
