# Scene -> packing and deck: the rendered inputs of one engine run.


rule render_deck:
    input:
        # the deck template of the run's engine is part of its provenance: editing it re-renders
        template=deck_template,
    output:
        deck=run_file(layout.DECK),
        resume=run_file(layout.RESUME_DECK),
        data=run_file(layout.DATA),
        scene=run_file(layout.SCENE),
    params:
        scene=simulation_params,
    # the simulation's own (run_priority): a longest run's deck is rendered first, so that its simulation can
    # start first
    priority: run_priority
    log:
        run_log("render_deck"),
    script:
        "../../scripts/render_deck.py"
