chute: {angle_deg: 20}
bed: {type: smooth}
integration: {dt: 5.0e-5, steps: 10}
