# Two discs colliding head-on in a free periodic box (no bed, no gravity), started from
# configs/two-discs.csv. With the paper's gamma_N = 1000/s the pair sticks (restitution 0,
# docs/model.md); a weaker damping lets it rebound:
#   chute-sim run configs/two-disc-collision.yaml --set contact.gamma_N=2
chute:
  angle_deg: 0
  length_R: 40
  gravity: 0
bed:
  type: none
particles:
  radius: 10.0
  mass: 1.0
effects:                        # the terms of the model this scene uses (off unless named)
  normal_damping: true
  clamp_normal_force: false
  friction: none
  gravity: false
initial:
  kind: file
  file: two-discs.csv
integration:
  integrator: gear-3/20
  dt: 1.0e-4
  end_time: 3.0
output:
  energy_every: 0.001           # s (10 steps of dt)
  trajectory_every: 0.001       # s (10 steps of dt)
