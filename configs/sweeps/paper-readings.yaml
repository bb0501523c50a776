# Which reading of Pöschel (1993) reproduces it: the paper's three cases (smooth bed 20°, rough bed
# 20°, steady state 10°) under every reading of the open choices listed in docs/model.md#open-choices,
# 8 seeds each, with verlet-exact-damping at the paper's dt = 1e-3 s (the one method stable there).
# scripts/experiments/paper-readings.sh runs it and scores every reading against the paper's 12
# claims (scripts/analysis/paper_claims.py --readings); docs/reports/paper-reproduction.md has the table.
#
# The design. The damping (as written; clamped at F_N >= 0; acting only while the contact closes)
# is the suspect the reproduction report names, so each of its three forms is crossed with the
# same 8-run two-level fraction of the seven other choices (a 2^(7-4) design of resolution III,
# generators levR = -gM.start2, bedFree = -gM.capE, bedInf = -start2.capE, R20 = gM.start2.capE,
# chosen so that its first row is the text's reading of every choice). The full product of the
# seven would be 128 readings per damping form, 3 x 128 x 24 runs; the fraction gives every main
# effect from 4 readings against 4, at the price of confounding it with two-factor interactions,
# which is enough to find the choices that matter. Four readings are added one at a time: eq. 6
# as printed with each damping form, whose friction pumps energy into the discs' spins within
# seconds (kept out of the fraction, where it would void half the rows), and a bed of half the
# flow discs' mass.
#   written / clamped / closing  effects.clamp_normal_force, effects.normal_damping_while
#   gM       contact.gamma_N 2000: eq. 4's gamma_N times the disc mass M, not M_eff = M/2
#   slipP    effects.slip_velocity as_printed: eq. 6's rotation term R (w_i - w_j)
#   capE     effects.coulomb_cap elastic_normal_force: mu times the elastic force only
#   levR     effects.lever_arm radius: the tangential force's lever R, not R - xi/2
#   bedFree  bed.friction false: no tangential force at the bed
#   bedInf   bed.effective_mass infinite_mass: M_eff = M on the bed (bedHalf: bed discs of mass M/2)
#   R20      particles.radius 20 (m; the paper gives no R), so that h < 100 is 5 R, not 10 R
#   start2   a packed start: lattice spacing 2.05 R, first row at 1.7 R, disturbance 0.02 R
# 28 readings x 3 cases x 8 seeds = 672 runs; seeds outermost, so that a sweep stopped early
# holds every reading over its first seeds.
scene: ../reproduce/smooth-20.yaml
output: out/readings
name: "{reading}/{case}/seed{seed}"
axes:
  seed: 1..8
  reading:
    written: {}
    written+gM+levR+bedFree+R20:
      contact.gamma_N: 2000
      effects.lever_arm: radius
      bed.friction: false
      particles.radius: 20
    written+start2+levR+bedInf+R20:
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
      particles.radius: 20
    written+gM+start2+bedFree+bedInf:
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      bed.friction: false
      bed.effective_mass: infinite_mass
    written+capE+bedFree+bedInf+R20:
      effects.coulomb_cap: elastic_normal_force
      bed.friction: false
      bed.effective_mass: infinite_mass
      particles.radius: 20
    written+gM+capE+levR+bedInf:
      contact.gamma_N: 2000
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
    written+start2+capE+levR+bedFree:
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.friction: false
    written+gM+start2+capE+R20:
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      particles.radius: 20
    clamped:
      effects.clamp_normal_force: true
    clamped+gM+levR+bedFree+R20:
      effects.clamp_normal_force: true
      contact.gamma_N: 2000
      effects.lever_arm: radius
      bed.friction: false
      particles.radius: 20
    clamped+start2+levR+bedInf+R20:
      effects.clamp_normal_force: true
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
      particles.radius: 20
    clamped+gM+start2+bedFree+bedInf:
      effects.clamp_normal_force: true
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      bed.friction: false
      bed.effective_mass: infinite_mass
    clamped+capE+bedFree+bedInf+R20:
      effects.clamp_normal_force: true
      effects.coulomb_cap: elastic_normal_force
      bed.friction: false
      bed.effective_mass: infinite_mass
      particles.radius: 20
    clamped+gM+capE+levR+bedInf:
      effects.clamp_normal_force: true
      contact.gamma_N: 2000
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
    clamped+start2+capE+levR+bedFree:
      effects.clamp_normal_force: true
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.friction: false
    clamped+gM+start2+capE+R20:
      effects.clamp_normal_force: true
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      particles.radius: 20
    closing:
      effects.normal_damping_while: closing
    closing+gM+levR+bedFree+R20:
      effects.normal_damping_while: closing
      contact.gamma_N: 2000
      effects.lever_arm: radius
      bed.friction: false
      particles.radius: 20
    closing+start2+levR+bedInf+R20:
      effects.normal_damping_while: closing
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
      particles.radius: 20
    closing+gM+start2+bedFree+bedInf:
      effects.normal_damping_while: closing
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      bed.friction: false
      bed.effective_mass: infinite_mass
    closing+capE+bedFree+bedInf+R20:
      effects.normal_damping_while: closing
      effects.coulomb_cap: elastic_normal_force
      bed.friction: false
      bed.effective_mass: infinite_mass
      particles.radius: 20
    closing+gM+capE+levR+bedInf:
      effects.normal_damping_while: closing
      contact.gamma_N: 2000
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.effective_mass: infinite_mass
    closing+start2+capE+levR+bedFree:
      effects.normal_damping_while: closing
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      effects.lever_arm: radius
      bed.friction: false
    closing+gM+start2+capE+R20:
      effects.normal_damping_while: closing
      contact.gamma_N: 2000
      initial.spacing_R: 2.05
      initial.first_row_height_R: 1.7
      initial.disturbance_R: 0.02
      effects.coulomb_cap: elastic_normal_force
      particles.radius: 20
    written+slipP:
      effects.slip_velocity: as_printed
    clamped+slipP:
      effects.clamp_normal_force: true
      effects.slip_velocity: as_printed
    closing+slipP:
      effects.normal_damping_while: closing
      effects.slip_velocity: as_printed
    clamped+bedHalf:
      effects.clamp_normal_force: true
      bed.effective_mass: half_flow_mass
  case:
    smooth-20: {}
    rough-20: {scene: ../reproduce/rough-20.yaml}
    steady-10: {scene: ../reproduce/steady-10.yaml}
summary:
  energy_times_s: [50, 100, 150]
slurm:
  time: "00:30:00"                      # the longest run (steady-10, 300 s) takes about 25 s here
  mem: 500M
  max_parallel: 50
