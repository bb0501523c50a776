%YAML 1.2
---
defaults: &d {dt: 1.0e-4}
chute: !!map {angle_deg: !!float 20, length_R: "50"}
bed:
  type: 'flat'
integration:
  <<: *d
  steps: !!int 10
  dt: *d
? seed
: [1, 2]
...
