# Reproduction of Poeschel 1993, section 3.4 (fig. 17): the steady state at 10 degrees on the smooth bed (the paper does not say which bed),
# with the observables the paper shows. The paper's constants and its dt = 1e-3 s; the integrator
# is verlet-exact-damping, the one method measured stable at that dt with the literal law
# (docs/reports/accuracy.md; the paper's Gear blows up at 1e-3 s). scripts/experiments/reproduce-paper.sh runs it
# over 8 seeds and renders the figures; step counts below are for dt = 1e-3 s.
chute:
  angle_deg: 10
  length_R: 50
bed:
  type: smooth
  radius_ratio: 0.66
  effective_mass: same_as_flow
particles:
  count: 400
  radius: 10.0
  mass: 1.0
  inertia_factor: 0.5
contact:
  k_N: 100
  gamma_N: 1000
  gamma_S: 300
  mu: 0.5
effects:                        # the terms of the model this scene uses (off unless named)
  normal_damping: true
  clamp_normal_force: false
  friction: haff_werner
  gravity: true
initial:
  kind: lattice
  spacing_R: 2.2
  disturbance_R: 0.05
  first_row_height_R: 2.5
integration:
  integrator: verlet-exact-damping
  dt: 1.0e-3
  end_time: 300.0
output:
  energy_every: 0.01            # s (10 steps of dt)
  trajectory_every: 0.5         # s (500 steps of dt)
  flush_interval: 10000
profiles:
  interval: 100                 # a frame every 0.1 s ...
  average: 50                   # ... averaged over 5 s windows
  bin_width_R: 1.0
  height_R: 80
clusters:
  interval: 500                 # a cluster frame with every trajectory frame
  lambda: 2.2                   # the paper's value
  min_steps: 5000               # the paper's 5000 steps (5 s)
  check_interval: 1             # every step, as the paper
regime:
  detect_kink: false
  steady_tolerance: 0.02        # mean T of the last 20 s within 2 % of the 20 s before
  steady_window: 20.0           # s
  kink_after_time: 10.0         # s: after the fall and landing
seed: 1
