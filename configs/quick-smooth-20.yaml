# A small, fast scene for a first run (under a second): 100 discs on the smooth bed at 20 degrees,
# the paper's contact constants, 5 s of simulated time.  chute-sim run configs/quick-smooth-20.yaml
chute:
  angle_deg: 20
  length_R: 25
bed:
  type: smooth
particles:
  count: 100
  radius: 10.0          # m; why 10 m: docs/model.md, "Choice of R"
effects:                        # the terms of the model this scene uses (off unless named)
  normal_damping: true
  clamp_normal_force: false
  friction: haff_werner
  gravity: true
integration:
  integrator: gear-3/16
  dt: 5.0e-5            # s; the paper's 1e-3 s blows Gear up on a packing (docs/model.md)
  end_time: 5.0         # s
output:
  energy_every: 0.01            # s (200 steps of dt)
  trajectory_every: 0.1         # s (2000 steps of dt)
