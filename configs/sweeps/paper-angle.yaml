# The angle sweep of the paper reproduction (docs/reports/paper-reproduction.md, "The angle sweep"):
# the paper's smooth-bed scene at its dt = 1e-3 s with verlet-exact-damping, on the smooth and the
# rough bed, at 10 to 30 degrees, two seeds, 60 s each: 20 runs, about 75 s on 2 free cores.
#   scripts/sweep run configs/sweeps/paper-angle.yaml            # on this machine
#   scripts/sweep submit configs/sweeps/paper-angle.yaml --wait  # as a Slurm job array
# Every key: docs/guide/sweeps.md.
scene: ../reproduce/smooth-20.yaml      # from this file's folder
output: out/sweeps/paper-angle          # from the current directory
set:
  integration.end_time: 60
axes:
  bed.type: [smooth, rough]
  chute.angle_deg: [10, 15, ..., 30]
  seed: 1..2
summary:
  energy_times_s: [10, 30, 60]
slurm:
  time: "00:20:00"                      # a run takes about 10 s here; the limit leaves room for slower nodes
  mem: 500M
  max_parallel: 20
