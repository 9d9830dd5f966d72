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
comparison:
  v: 1.0
  N: 10
  horizon: 20
  steps: 150
  grid: 11
  pose0: [0.0, -4.5, 2.5]
  q_lateral: 1.0
  q_heading: 1.0
  r_omega: 1.0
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
