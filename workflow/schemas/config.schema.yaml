$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  shearcell configuration: one base scene (defaults = thesis table 4.1) and named
  studies, each a list or grid of overrides of that scene. SI units throughout.
type: object
additionalProperties: false
properties:
  engine:
    type: string
    enum: [lammps, liggghts]
    default: lammps
    description: DEM engine that runs the decks - LAMMPS from PyPI, or LIGGGHTS 3.8 from Debian (apt-get install liggghts; takes inertia disc, the only one it has in 2D).
  results:
    type: string
    pattern: "^[A-Za-z0-9_/][A-Za-z0-9_./-]{0,127}$"
    default: results
    description: Folder (relative to the working directory) that receives one sub-folder per study and run.
  idle_cores:
    type: boolean
    default: false
    description: Whether a simulation takes the cores that other runs leave idle as MPI ranks, on a local invocation (snakemake --cores N) - a one-run study, or the last run of a study - chosen again at each segment and recorded in run.json as ranks_by_segment; ignored with --set-resources simulate:tasks=N (the ranks you chose) and on Slurm. Faster, but a rerun does not repeat the run - which segments find idle cores depends on when the other runs end, and the trajectory on the ranks - so off unless you ask (on the command line --config idle_cores=True).
  scene:
    type: object
    default: {}
    additionalProperties: false
    description: The base scene; every study starts from it. Defaults reproduce the thesis standard case (table 4.1).
    properties:
      diameter:
        maximum: 1
        minimum: 1.0e-5
        type: number
        default: 0.01
        description: Particle diameter d [m] (thesis 10 mm).
      density:
        maximum: 1.0e+5
        minimum: 1
        type: number
        default: 964
        description: Particle material density [kg/m^3]; particles carry the mass of a sphere of this density.
      youngs_modulus:
        maximum: 1.0e+13
        minimum: 1.0e+3
        type: number
        default: 6.0e+8
        description: Young's modulus E of particles and rings [Pa] (thesis 600 MPa).
      poisson_ratio:
        type: number
        minimum: 0
        exclusiveMaximum: 0.5
        default: 0.35
        description: Poisson ratio nu of particles and rings [-].
      friction:
        type: number
        minimum: 0
        maximum: 10
        default: 0.8
        description: Particle-particle Coulomb friction coefficient mu [-].
      wall_friction_inner:
        type: number
        minimum: 0
        maximum: 10
        default: 1.0
        description: Particle-inner-ring friction coefficient [-].
      wall_friction_outer:
        type: number
        minimum: 0
        maximum: 10
        default: 1.0
        description: Particle-outer-ring friction coefficient [-].
      damping:
        type: number
        exclusiveMinimum: 0
        maximum: 1.2
        default: 0.12
        description: >
          Tsuji viscous damping scale alpha of thesis table 2.1 [-]; mapped once, in
          shearcell.contact, to the restitution coefficient the engine takes (0.12 -> e = 0.79).
      inner_radius:
        maximum: 100
        minimum: 1.0e-4
        type: number
        default: 0.1
        description: Radius R of the rotating inner ring [m] (10 d; the thesis does not state it).
      gap:
        maximum: 100
        minimum: 1.0e-4
        type: number
        default: 0.15
        description: Gap width H between inner and outer ring [m] (thesis ~15 d); must hold at least 3 diameters.
      omega:
        maximum: 1.0e+4
        minimum: 1.0e-3
        type: number
        default: 10
        description: Angular velocity Omega of the inner ring [rad/s], counter-clockwise.
      solid_fraction:
        minimum: 0.05
        type: number
        exclusiveMaximum: 0.9069
        default: 0.81
        description: Target global solid fraction alpha (eq 2.14); the packing reports the value it reaches.
      packing:
        type: string
        enum: [triangular, circular, random]
        default: triangular
        description: >
          Initial placement (thesis 3.4) - triangular lattice (alpha up to ~0.85), concentric rings
          (up to ~0.78) or random (uniform positions relaxed until no two particles overlap; up to
          0.81; the only placement for a bimodal size distribution).
      size_distribution:
        type: string
        enum: [monodisperse, bimodal, uniform, lognormal]
        default: monodisperse
        description: >
          Particle sizes (thesis 4.2.3) - all of diameter d; a bimodal mix of large (diameter d)
          and small (size_ratio d) particles in the number fraction small_fraction; uniform
          diameters between d (1 - size_spread) and d (1 + size_spread) (d the mean); or lognormal,
          ln D normal about ln d (d the median) with standard deviation size_spread, cut at two
          standard deviations. All but monodisperse need packing random; the time step follows the
          smallest diameter.
      size_spread:
        type: number
        exclusiveMinimum: 0
        maximum: 0.6
        default: 0.2
        description: Width of a continuous size distribution - the relative half-width (uniform) or the standard deviation of ln D (lognormal) [-].
      size_ratio:
        minimum: 0.1
        type: number
        exclusiveMaximum: 1
        default: 0.8
        description: Diameter of the small particles / d, for size_distribution bimodal [-].
      small_fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.5
        description: Number fraction of small particles, for size_distribution bimodal [-].
      control:
        type: string
        enum: [volume, pressure]
        default: volume
        description: >
          volume - both rings fixed in radius (the thesis's cell; the packing keeps its area);
          pressure - the outer ring moves radially under a servo so that the time-mean radial
          stress on it equals pressure. The gap and solid_fraction then give the initial packing
          (a loose one that the servo compresses); the wall may grow to inner_radius + 2 gap, where
          the run stops as unstable. Planar mode, either engine (docs/rheology.md,
          "Pressure control"; on LIGGGHTS the ring follows the servo in steps, docs/engines.md).
      pressure:
        type: [number, "null"]
        minimum: 0.001
        maximum: 1.0e+7
        default: null
        description: >
          Target radial stress on the outer ring for control pressure [Pa], in the bins' convention
          (2D stress over the cell thickness h); required with control pressure, unused otherwise.
      mode:
        type: string
        enum: [planar, monolayer]
        default: planar
        description: >
          planar - true 2D (dimension 2, enforce2d; discs moving in the plane, spheres' mass);
          monolayer - the thesis's quasi-2D cell, a 3D monolayer of spheres on a floor under gravity
          below a lid, both with friction floor_friction; only this mode renders gravity, floor,
          lid and the optional confining force.
      gravity:
        maximum: 1000
        minimum: 1.0e-3
        type: number
        default: 9.81
        description: Gravitational acceleration pulling particles onto the floor [m/s^2], mode monolayer only.
      floor_friction:
        type: number
        minimum: 0
        maximum: 10
        default: 0.1
        description: Particle-floor and particle-lid friction coefficient [-] (thesis table 4.1, bottom/top 0.1), mode monolayer only.
      lid_height:
        maximum: 10
        minimum: 1.0e-6
        type: [number, "null"]
        default: null
        description: >
          Height of the lid above the floor [m], mode monolayer only; null means 2 d, room for
          particles to climb over each other (thesis fig 4.11a); must exceed d.
      confine:
        type: boolean
        default: false
        description: >
          Mode monolayer only - the thesis's artificial force in the third direction (fig 4.11b):
          every particle centre is held at its resting height on the floor (the z force is
          cancelled, so no particle climbs), the floor load stays that of gravity.
      agitation:
        maximum: 100
        type: number
        minimum: 0
        default: 0.1
        description: Standard deviation of the random initial velocity components [m/s]; lets a volume-controlled lattice reach the ring.
      seed:
        type: integer
        minimum: 0
        maximum: 2147483647
        default: 1
        description: Random seed of the initial velocities; the same scene, engine build and rank count reproduce the same run.
      n_res:
        maximum: 1000
        minimum: 0.1
        type: number
        default: 12
        description: Collision resolution - time steps per Hertz collision time at the ring speed (eq 3.1).
      time:
        maximum: 1.0e+5
        minimum: 1.0e-4
        type: number
        default: 10
        description: Simulated time [s]; with a target (target_sigma_T, target_torque) the most a run may simulate, its budget.
      target_sigma_T:
        type: [number, "null"]
        exclusiveMinimum: 0
        maximum: 0.5
        default: null
        description: >
          Accuracy on demand - the relative standard error of the area-mean sigma_T to run until
          (e.g. 0.05). With a target the run goes in segments of segment_time and stops once it is
          steady by the drift test and every target is met (or at time, the budget); null runs
          exactly time. Error by tau_int with the stopping rule's guards (docs/statistics.md).
      target_torque:
        type: [number, "null"]
        exclusiveMinimum: 0
        maximum: 0.5
        default: null
        description: >
          Accuracy on demand - the relative standard error of the inner ring's mean torque
          (ring_torque.dat) to run until; as target_sigma_T, and both must be met where both are set.
      min_time:
        type: number
        minimum: 0
        maximum: 1.0e+5
        default: 2
        description: With a target, the least simulated time before a run may stop [s]; at most time.
      segment_time:
        type: number
        exclusiveMinimum: 0
        maximum: 1.0e+4
        default: 1
        description: >
          With a target, the simulated time between two decisions [s], rounded to whole snapshot
          intervals (at least 5, and at most time: the budget is whole segments, never more than
          time); each segment ends with a restart file, which a killed run resumes from, and the
          snapshot at a segment end is not analysed.
      warmup:
        type: number
        minimum: 0
        maximum: 1.0e+5
        default: 0
        description: >
          With a target, the simulated time a run neither judges nor averages [s]: the stopping
          rule's window, the drift test and the reported means all start after it (at the steady
          start where that is later), so that a slow transient the steady-state test cannot see in
          a short window is paid before anything is judged. A monodisperse packing at solid
          fraction 0.77 goes on ordering for about 70 s, and its stresses with it
          (docs/statistics-results.md); a warm-up removes that bias from a run's mean, not the
          scatter between seeds (replicas measure it). 0 judges from the first snapshot; at most
          time less 10 snapshot intervals.
      transient:
        maximum: 1.0e+5
        type: number
        minimum: 0
        default: 2
        description: Fixed initial period discarded from time averages [s] (thesis 2 s), used when transient_method is fixed; must be shorter than time.
      transient_method:
        type: string
        enum: [mser, fixed]
        default: mser
        description: How the start of the steady state is chosen - mser (detected by MSER-5 on the domain sigma_D series after the first snapshot) or fixed (the transient key).
      sample_interval:
        maximum: 1.0e+4
        minimum: 1.0e-6
        type: number
        default: 0.05
        description: >
          Simulated time between snapshots (atom and contact dumps) [s]. In steps it is a
          whole multiple of the ring-torque stride (about n_res steps, shearcell.scene.Scene.torque_every):
          rounded by at most n_res/2 steps where no divisor fits.
      n_bins:
        type: integer
        minimum: 1
        maximum: 1000
        default: 13
        description: Number of radial bins across the gap (thesis 13).
      weights:
        type: string
        enum: [exact, chord]
        default: exact
        description: Lätzel bin weights - exact circle-annulus intersection area, or the thesis's straight-chord approximation (eq 3.4).
      thickness:
        maximum: 10
        minimum: 1.0e-6
        type: [number, "null"]
        default: null
        description: Cell thickness h [m] that turns 2D stresses [N/m] into Pa; null means one particle diameter (a monolayer).
      snapshot_stride:
        maximum: 1000000
        type: integer
        minimum: 1
        default: 1
        description: >
          Analyse every k-th snapshot only - the accuracy of a k times longer sample_interval,
          measured without rerunning the engine (analysis only).
      average_until:
        maximum: 1.0e+5
        minimum: 1.0e-4
        type: [number, "null"]
        default: null
        description: >
          Analyse the snapshots up to this simulated time only [s] - the accuracy of a shorter run,
          measured without rerunning the engine (analysis only); null means the whole run.
      cg_kernel:
        type: string
        enum: [gaussian, lucy]
        default: lucy
        description: >
          Kernel of the second coarse-graining (bins_cg.csv, contact stress spread along the branch lines) -
          Lucy (compact, width = its cut-off) or Gaussian (width = its standard deviation, cut at 3 widths)
          (analysis only).
      cg_width:
        type: number
        minimum: 0.1
        maximum: 10
        default: 1.0
        description: >
          Width of the coarse-graining kernel in particle diameters: the Lucy cut-off or the Gaussian
          standard deviation (analysis only).
      inertia:
        type: [string, "null"]
        enum: [sphere, disc, null]
        default: null
        description: >
          Rotational inertia of a particle - solid sphere (2/5 m r^2, as the thesis) or disc (1/2 m r^2).
          null (or left out) takes the engine's - sphere with lammps, disc with liggghts (the only one its 2D
          nve/sphere has), sphere in the monolayer mode on either; an explicit sphere with engine liggghts
          in the planar mode is refused.
  studies:
    type: object
    minProperties: 1
    description: Named studies; the workflow runs all of them. Study names are letters, digits, '_' and '-'.
    propertyNames:
      pattern: "^[A-Za-z][A-Za-z0-9_-]{0,63}$"
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        description:
          type: string
          description: Free text for humans; never rendered into a deck.
        engine:
          type: string
          enum: [lammps, liggghts]
          description: Engine of this study's runs (default - the top-level engine).
        stability_map:
          type: boolean
          description: Also draw stability.png - each run's changed parameter, coloured ok / unstable.
        snapshots:
          type: boolean
          description: Also draw packing.png per run - the first and the last snapshot, particles coloured by their stress (thesis figs 4.8, 4.11, cover).
        thesis_figures:
          type: object
          description: Thesis figure numbers to put in the figure titles, per figure kind (e.g. deviatoric_fraction - "4.4"); labels only.
          additionalProperties: false
          properties:
            deviatoric_fraction: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            sigma_T: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            velocity: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            torque: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            timeseries: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            packing: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            shear_rate: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
            mu_I: {type: string, pattern: "^[0-9]+[.][0-9]+[a-z]?$"}
        tradeoff_reference:
          type: string
          pattern: "^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"
          description: Name of this study's reference run (the finest setting); also build tradeoff.csv and pareto.png (every run's cost and errors against it), tradeoff_profiles.csv and tradeoff_profiles.png (each setting's profiles and their difference from the reference's).
        replicas:
          type: integer
          minimum: 1
          maximum: 100
          default: 1
          description: Runs per setting - replica k >= 2 of run <name> is <name>_r<k> with seed + k - 1 (independent initial velocities); summary.csv gives each setting's ensemble mean with the seed scatter s/sqrt(k) as its error (docs/statistics.md, error bars across seeds), the profile figures draw it, and the trade-off table averages a setting's replicas.
        rheology:
          type: boolean
          description: Also build rheology.csv (every bin of every run with its I, mu, solid fraction and the flowing flag), rheology.json (mu(I) and Phi(I) fitted over the flowing bins, with 95 % intervals) and rheology.png (docs/rheology.md).
        shear_rate_curve:
          type: boolean
          description: Also build curves.csv, fits.json, shear_rate.png and mu_I.png (stress vs shear rate, slope fits per solid fraction, mu(I)); the runs must share d and density.
        scene:
          type: object
          description: Overrides of the base scene that hold for every run of this study (same keys as scene).
        vary:
          type: object
          description: Grid of overrides - each key lists values; one run per combination, named from the values (e.g. alpha0.81).
          additionalProperties:
            type: array
            minItems: 1
        runs:
          type: array
          description: Explicit list of runs, each a mapping of overrides with an optional 'name'.
          items:
            type: object
required: [studies]
