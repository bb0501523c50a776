chute:
  angle_deg: 0
  gravity: 0
bed:
  type: none
initial:
  kind: file
  file: "two discs.csv"
integration:
  integrator: velocity-verlet
  dt: 1.0e-5
  steps: 0
