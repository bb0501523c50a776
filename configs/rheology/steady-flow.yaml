# Steady flows for the rheology report (docs/reports/rheology.md): the bouncing material of
# configs/bouncy-rough-17.yaml (linear spring-dashpot clamped at F_N >= 0, e = 0.85 head-on after a
# 0.05 s contact; Cundall-Strack tangential spring k_T = 2/7 of the normal stiffness and mu = 0.5;
# the paper's rough bed) with radii drawn uniformly from [0.8, 1.2] times the mean (R below is the
# smallest radius, 8 m): equal discs crystallise into a hexagonal block that slides over the bed
# as a whole (phi = 0.89, I = 0 in the bulk at 15 and 17 degrees), the spread keeps the flow
# amorphous. Chute length 62 R = 496 m, about 25 mean diameters; 400 discs are about 16 layers.
# The coarse-grained fields are written live, every 0.2 s averaged over 50 s windows, with
# per-height steadiness flags. The sweep configs/sweeps/rheology.yaml varies angle and depth.
chute:
  angle_deg: 20
  length_R: 62
bed:
  type: rough
  radius_ratio: 0.66
particles:
  count: 400
  radius: {distribution: uniform, min: 8.0, max: 12.0}
  mass: 1.0                     # kg, of a disc of radius R = 8 m; a disc of radius r has (r/R)^2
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
  spacing_R: 3.2
  disturbance_R: 0.05
  first_row_height_R: 2.5
integration:
  integrator: velocity-verlet
  dt: 1.0e-3
  end_time: 1000.0
output:
  energy_every: 1               # s (1000 steps of dt)
  trajectory_every: 10          # s (10000 steps of dt)
  flush_interval: 50000
coarse_grain:
  interval: 200
  average: 250
  kernel: lucy
  width_R: 1.0
  bin_width_R: 1.0
  height_R: 80
  steady_tolerance: 0.1
seed: 1
