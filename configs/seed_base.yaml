# The seed paper's base scene (D'Amico, Tu & Singh): a sheared bidisperse monolayer
# (size ratio 1.4, equal areas) at phi = 0.78 under imposed stress sigma~ = 3, with
# Stokes drag, tangential lubrication regularised at contact, linear springs and
# the Critical Load Model (mu = 1), 40 strain units sampled every 0.1 strain.
#
# Spring constants (PHYSICS.md §8.5): the largest contact forces scale with the
# imposed stress, F_max ~ (2-3) sigma~ F0, so kn >~ 50-100 sigma~ F0/a, and not below
# ~1e3 F0/a so that F0 is an overlap <= 1e-3 a. kn = 1000, kt = kn/2 gives a
# maximum overlap of 0.75 % (mean of the per-sample maximum 0.51 %) over 2 strain
# units at N = 500 -- well below the seed's 3 % target. Scale kn with sigma~ for
# other stresses (e.g. kn = 1e4 at sigma~ = 100) and check `max_overlap`.
#
# Cost: about 1.7e4 steps per strain unit; about 7.5 ms per step at N = 1000 on 2
# cores, i.e. ~1.5 h for the 40 strain units.
schema_version: 1
name: seed_base
seed: 1
particles:
  n: 1000
  area_fraction: 0.78
  size_ratio: 1.4
control:
  type: stress
  stress: 3.0
models:
  - type: stokes_drag
  - type: lubrication
    regularization: 1.0e-3
    cutoff_gap: 0.5
    mode: tangential
  - type: linear_spring_contact
    kn: 1000.0
    kt: 500.0
    friction:
      type: critical_load
      mu: 1.0
      bound: mu_(Fn-F0)
    dashpot:
      relaxation_time: 1.0e-3
integrator:
  type: euler
  disp_max: 1.0e-3
stress:
  volume_thickness: 1.0
  einstein: none
run:
  strain: 40.0
observers:
  - type: rheology
    every: 0.1
  - type: loops
    every: 0.1
    max_order: 8
