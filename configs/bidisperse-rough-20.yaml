# A bidisperse mixture on the rough bed at 20 degrees, for size segregation: 300 discs, a quarter
# of them (by number) three times the radius of the rest. The paper's constants and law; the
# integrator and dt of configs/reproduce/ (verlet-exact-damping at 1e-3 s, the paper's step).
# R is the small radius (10 m): lengths in R and M = 1 kg refer to it, so a large disc weighs
# M (30/10)^2 = 9 kg, and the rough bed's gaps, sized for R, hold the small discs too.
# The lattice pitch must hold two large discs: spacing_R > 2 x 3 = 6, and the lowest row must
# clear the bed with a large disc: first_row_height_R - disturbance_R > 3 + radius_ratio.
# docs/guide/recipes.md ("A bidisperse mixture: does it segregate?") reads the result.
chute:
  angle_deg: 20
  length_R: 150
bed:
  type: rough
  radius_ratio: 0.66
  effective_mass: same_as_flow
particles:
  count: 300
  radius: {distribution: bidisperse, small: 10.0, large: 30.0, large_fraction: 0.25, fraction_of: number}
  mass: 1.0                     # kg, of a disc of radius R = 10 m
  inertia_factor: 0.5
contact:
  k_N: 100
  gamma_N: 1000
  gamma_S: 300
  mu: 0.5
effects:
  normal_damping: true
  clamp_normal_force: false
  friction: haff_werner
  gravity: true
initial:
  kind: lattice
  spacing_R: 6.2
  disturbance_R: 0.05
  first_row_height_R: 4.0
integration:
  integrator: verlet-exact-damping
  dt: 1.0e-3
  end_time: 200.0
output:
  energy_every: 0.1             # s (100 steps of dt)
  trajectory_every: 1           # s (1000 steps of dt)
  flush_interval: 10000
seed: 1
