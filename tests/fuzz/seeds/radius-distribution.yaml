chute:
  angle_deg: 15
  length_R: 40
bed:
  type: rough
particles:
  count: 50
  radius:
    distribution: lognormal
    median: 10
    sigma: 0.2
    min: 7
    max: 15
initial:
  spacing_R: 4.4
  first_row_height_R: 3
integration:
  dt: 0.001
  steps: 100
