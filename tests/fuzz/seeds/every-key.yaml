chute:
  angle_deg: -12.5
  length_R: 40
  gravity: 9.81
bed:
  type: rough
  radius_ratio: 0.5
  effective_mass: infinite_mass
particles:
  count: 64
  radius: 1.0e-3
  mass: 2
  inertia_factor: 0.4
contact:
  k_N: 1.0e6
  gamma_N: 0
  gamma_S: 300
  mu: 0.25
effects:
  normal_damping: true
  clamp_normal_force: true
  friction: none
  rotation: false
  gravity: true
initial:
  kind: lattice
  spacing_R: 2.5
  disturbance_R: 0.1
  first_row_height_R: 3
integration:
  integrator: verlet-exact-damping
  dt: 1e-4
  end_time: 0.5
output:
  energy_interval: 0
  trajectory_interval: 10
  flush_interval: 1
seed: 18446744073709551615
