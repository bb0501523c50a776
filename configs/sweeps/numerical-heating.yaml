# Numerical heating: could the paper's own runs have been lifted out of the damping's glue by an
# explicit integrator that creates energy? The paper's smooth-bed scene, its literal law, with the
# paper's Gear predictor-corrector near its measured stability limit (5.95e-5 s,
# docs/reports/accuracy.md#stability-limits; the paper ran it at 1e-3 s) and with velocity Verlet
# near its own (7.23e-4 s), 2 seeds each. The energy guard is off (warn, at a residual of 1e6) so
# that a run that creates energy goes on and shows what that energy does; the overlap guard still
# stops a run whose discs pass through each other. Only the energy series and the regime detector
# are written. scripts/experiments/paper-readings.sh runs it after the readings sweep and
# scripts/analysis/numerical_heating.py compares it with the split method's literal and clamped
# readings (docs/reports/paper-reproduction.md, "Numerical heating").
scene: ../reproduce/smooth-20.yaml
output: out/readings/heating
name: "{method}/seed{seed}"
set:
  output.trajectory_interval: 0
  profiles.interval: 0
  clusters.interval: 0
  guards.max_energy_residual: 1.0e6
  guards.on_trip: warn
axes:
  seed: 1..2
  method:
    gear-5.0e-5:
      integration.integrator: gear-3/16
      integration.dt: 5.0e-5
      integration.end_time: 40
      output.energy_interval: 200
      output.flush_interval: 200000
    gear-5.5e-5:
      integration.integrator: gear-3/16
      integration.dt: 5.5e-5
      integration.end_time: 40
      output.energy_interval: 182
      output.flush_interval: 182000
    gear-5.9e-5:
      integration.integrator: gear-3/16
      integration.dt: 5.9e-5
      integration.end_time: 40
      output.energy_interval: 169
      output.flush_interval: 169000
    gear-6.1e-5:
      integration.integrator: gear-3/16
      integration.dt: 6.1e-5
      integration.end_time: 40
      output.energy_interval: 164
      output.flush_interval: 164000
    gear-6.5e-5:
      integration.integrator: gear-3/16
      integration.dt: 6.5e-5
      integration.end_time: 40
      output.energy_interval: 154
      output.flush_interval: 154000
    verlet-5.0e-4:
      integration.integrator: velocity-verlet
      integration.dt: 5.0e-4
      integration.end_time: 150
      output.energy_interval: 20
      output.flush_interval: 20000
    verlet-6.5e-4:
      integration.integrator: velocity-verlet
      integration.dt: 6.5e-4
      integration.end_time: 150
      output.energy_interval: 15
      output.flush_interval: 15000
    verlet-7.0e-4:
      integration.integrator: velocity-verlet
      integration.dt: 7.0e-4
      integration.end_time: 150
      output.energy_interval: 14
      output.flush_interval: 14000
    verlet-7.5e-4:
      integration.integrator: velocity-verlet
      integration.dt: 7.5e-4
      integration.end_time: 150
      output.energy_interval: 13
      output.flush_interval: 13000
    verlet-1.0e-3:
      integration.integrator: velocity-verlet
      integration.dt: 1.0e-3
      integration.end_time: 150
      output.energy_interval: 10
      output.flush_interval: 10000
summary:
  energy_times_s: [10, 30, 40]
slurm:
  time: "00:30:00"
  mem: 500M
