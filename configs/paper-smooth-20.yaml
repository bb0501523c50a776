# Poeschel 1993, section 3.2 (figs 3-11): 400 discs on the smooth bed, alpha = 20 degrees.
# The paper's constants (gamma_N = 1000/s, gamma_S = 300/s, k_N = 100 N/m^1.5, mu = 0.5, M = 1 kg,
# L = 50 R, R_S = 0.66 R, M_eff = M/2 for all contacts, attractive damping kept) and its
# integrator. Two choices differ from the paper's text, both measured (docs/model.md):
#   - dt = 5e-5 s: the paper's dt = 1e-3 s makes Gear blow the packing up within seconds
#     (gamma_N dt = 1); reproduce it literally with --set integration.dt=0.001.
#   - R = 10 m: the paper does not give R.
# The paper's snapshots at 90,000 and 110,000 steps of 1e-3 s are t = 90 s and 110 s.
chute:
  angle_deg: 20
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
  integrator: gear-3/16
  dt: 5.0e-5
  end_time: 150.0
output:
  energy_every: 0.01            # s (200 steps of dt)
  trajectory_every: 0.5         # s (10000 steps of dt)
  flush_interval: 20000
seed: 1
