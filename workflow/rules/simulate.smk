# Deck -> engine run: dumps, engine log and run metadata.


rule simulate:
    input:
        deck=f"{RESULTS}/{{study}}/{{run}}/deck.lmp",
        data=f"{RESULTS}/{{study}}/{{run}}/atoms.data",
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
    output:
        atoms=f"{RESULTS}/{{study}}/{{run}}/atoms.dump",
        contacts=f"{RESULTS}/{{study}}/{{run}}/contacts.dump",
        engine_log=f"{RESULTS}/{{study}}/{{run}}/log.lammps",
        meta=f"{RESULTS}/{{study}}/{{run}}/run.json",
    params:
        engine=config["engine"],
    resources:
        mpi="",
        tasks=1,
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/simulate.log",
    script:
        "../../scripts/simulate.py"
