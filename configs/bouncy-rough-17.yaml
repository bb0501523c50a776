# Beyond the paper: a material that bounces. The paper's constants glue discs together (e = 0 at
# every speed: chute-sim check says so); here a head-on pair of discs rebounds with e = 0.85 after a
# contact of 0.05 s (the linear spring-dashpot, clamped at F_N >= 0), with a Cundall-Strack
# tangential spring and mu = 0.5 (k_T = 2/7 of the normal stiffness, a common choice), on the
# paper's rough bed. At 14 degrees this pile stops within 40 s; at 17 degrees it keeps flowing, its
# mean speed still rising slowly at 200 s (22, 27, 32, 32, 39 m/s at 40 ... 200 s; regime.steady_*
# reports whether it saturates); at 20 degrees it accelerates faster. R and M as in the paper
# configs; velocity Verlet at 50 steps per contact (docs/guide/recipes.md, "A bouncing material").
chute:
  angle_deg: 17
  length_R: 50
bed:
  type: rough
  radius_ratio: 0.66
particles:
  count: 400
  radius: 10.0
  mass: 1.0
contact:
  normal_law: linear
  restitution: 0.85
  contact_time: 0.05
  k_T: 565
  mu: 0.5
effects:
  normal_damping: true
  clamp_normal_force: true
  friction: cundall_strack
  gravity: true
initial:
  kind: lattice
  spacing_R: 2.2
  disturbance_R: 0.05
  first_row_height_R: 2.5
integration:
  integrator: velocity-verlet
  dt: 1.0e-3
  end_time: 200.0
output:
  energy_every: 0.1             # s (100 steps of dt)
  trajectory_every: 1           # s (1000 steps of dt)
  flush_interval: 10000
profiles:
  interval: 100
  average: 50
regime:
  steady_tolerance: 0.02
  steady_window: 10.0
seed: 1
