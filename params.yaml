# Every section's parameters (the DVC params file). Notebooks take the same keys; the values
# under `shared` go to every section. Change one and `dvc repro` reruns that section and the
# report: e.g. `dvc exp run -S mpc2.horizon=30`. `icmpc params SECTION` lists a section's keys
# with their type, range, default and meaning (the schema: lib/icmpc/params.py); every key is
# required, unknown keys are errors. Numbers follow YAML 1.2: 1e-9 is a number.
shared:
  dt: 0.1          # sampling time [s]; the seed never gives it (see icmpc.models)
  x_max: 5.0       # |x_i| <= x_max (Section 1.2.2)
  u_max: 1.0       # |u| <= u_max
nominal_ic:
  v: 1.0
  N: 60            # C_N with N = 60 contains the report's x0 at dt = 0.1
  steps: 150
  Q: [1.0, 1.0]    # LQR weights (diagonal); the report does not give them
  R: 1.0
  x0: [-5.0, 4.2]
robust_ic:
  v_min: 0.8
  v_max: 1.0
  N: 60
  steps: 150
  Q: [1.0, 1.0]
  R: 1.0
  x0: [-5.0, 4.0]
  seed: 0          # the random speed sequence inside [v_min, v_max]
improved_ic:
  v: 1.0
  N: 10
  steps: 150
  variant: lifted  # lifted: (1.20)-(1.21); minkowski: (1.22) (both are run; this one is recorded)
  Q: [1.0, 1.0]
  R: 1.0
  pose0: [0.0, -4.5, 0.75]   # error (-4.5, 0.75): inside C_10, far outside Omega (c > 0 at first)
  heading: 0.0     # the line: the x axis
mpc1:
  horizon: 20
  steps: 400
  Q: [1.0, 1.0, 0.5]
  R: [0.1, 0.1]
  u_min: [0.0, -1.5]
  u_max: [2.0, 1.5]
  offset: [0.4, -0.3, 0.2]   # start pose minus the reference's first pose
  reference: circle
  reference_params: {radius: 2.0, speed: 0.5}
  on_infeasible: raise
mpc2:
  horizon: 20
  steps: 400
  Q: [1.0, 1.0, 0.5]
  R: [0.1, 0.1]
  u_min: [0.0, -1.5]
  u_max: [2.0, 1.5]
  offset: [0.4, -0.3, 0.2]
  reference: figure_eight
  reference_params: {size: 2.0, period: 40.0}
  on_infeasible: raise
comparison:        # the fair IC-versus-MPC study (issue 8): IC, MPC1 and MPC2 on the same model,
                   # sets, weights, N and starts (the tracking IC's design for each reference)
  N: 20            # steps of the IC's C_N and the MPC horizon
  steps: 150       # closed-loop steps per start
  grid: 10         # cells per axis of each region-of-attraction slice (raise for finer maps)
  converge_tol: 0.01         # converged: final |e| <= this, with no constraint violated
  volume_starts: 1000        # iid uniform starts per task in X: region-of-attraction volumes
  volume_seed: 0
  batch_starts: 100000       # the explicit IC's volume from batch closed loops (1000000: ~30 s per task)
  timing_states: 200         # states per task on which every controller's step is timed
  tube_volume_lps: 300       # support LPs per task bounding the tube MPC's feasible-set volume
  # MPC1 against MPC2 where they differ (the study's figure eight, these two references in
  # the robot frame, and the original's world-frame MPC on the circle and the figure eight)
  pairs:
    starts: 300              # iid uniform starts per reference, the same for both
    seed: 1
    sinusoid: {speed: 0.5, amplitude: 1.0, wavelength: 10.0, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
    varying_speed_circle: {radius: 2.0, speed: 0.5, speed_amplitude: 0.1, speed_period: 20.0, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
    world_offset: [1.0, 1.0, 1.0]   # world frame: starts within +- this of the first pose
    world_omega_max: 1.5
  directions: 150
  Q: [1.0, 1.0, 0.5]
  R: [0.1, 0.1]
  v_bounds: [0.0, 2.0]
  line: {speed: 1.0, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
  circle: {radius: 2.0, speed: 0.5, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
  figure_eight: {size: 2.0, period: 40.0, e_max: [0.5, 0.5, 0.5], omega_delta: 0.2}
  seed: {v: 1.0, Q: [1.0, 1.0], R: 1.0}    # the seed's 2-D problem (x_max, u_max of shared)
  # the original report's own comparison, kept as a row: improved IC (C_N with N steps, fixed
  # speed) against MPC1 (its own horizon, free speed, no terminal ingredients)
  original: {N: 10, horizon: 20, pose0: [0.0, -4.5, 2.5], q_lateral: 1.0, q_heading: 1.0, r_omega: 1.0}
  scheduler: ""    # a Dask scheduler (tcp://host:8786); "": a local cluster on this machine
  workers: 0       # local cluster workers; 0: one per core (results are the same for any)
ic_tracking:       # the tracking IC (beyond the report): robot-frame error, both inputs
  N: 20            # steps of the inner-approximated robust C_N
  steps: 300
  directions: 150  # support directions per step of the inner C_k
  Q: [1.0, 1.0, 0.5]
  R: [0.1, 0.1]
  v_bounds: [0.0, 2.0]        # the robot's speed [m/s]
  start_gauge: 0.9            # start: 0.9 x the vertex of C_N farthest out of Omega
  line: {speed: 1.0, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
  circle: {radius: 2.0, speed: 0.5, e_max: [1.0, 1.0, 1.0], omega_delta: 0.5}
  # one robust design over the whole figure eight needs a smaller box and delta (larger ones
  # give an empty Omega: the (v_r, omega_r) range is wide)
  figure_eight: {size: 2.0, period: 40.0, e_max: [0.5, 0.5, 0.5], omega_delta: 0.2}
