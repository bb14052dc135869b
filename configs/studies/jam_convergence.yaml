# Is each N = 500 jam converged? (docs/reproduction.md, "The jamming line at N = 1000
# and 2000", the convergence of each jam.) The five states where the N = 500 sweep
# stopped, from the same packing (seed 1, N = 500) as the jamming-line sweep's N = 500
# seed-1 points, each run again with one setting changed: (a) explicit springs with
# the step capped at the contact relaxation time tau = min(1/(2 kn) + tau_dashpot,
# 1/(0.70 kt)) (PHYSICS.md §6.6; at sigma~ 30 only, see below); (b) implicit springs at a 3x smaller step
# (disp_max 3.33e-4); (c) the springs 3x and 10x stiffer (kn = 300 and 1000 sigma~,
# kt = kn / 2: the overlap falls by the same factor). The baseline (implicit,
# disp_max 1e-3, kn = 100 sigma~) is the jamming-line point. The same standstill jam
# test and budget as there (30 CPU-minutes, 5 strain units). The real N = 500 jam
# (mu 10, sigma~ 30) first. Rate control at the jammed configurations is
# benchmarks/jam_rate_control.py. A committed store, so a fresh clone continues it:
#   OMP_THREAD_LIMIT=1 OPENBLAS_NUM_THREADS=1 loopdem sweep configs/studies/jam_convergence.yaml \
#     --out runs/jam_convergence --workers 2
schema_version: 1
name: jam_convergence
base: ../seed_base.yaml
store: ../../docs/sweeps/jam-convergence
set:
  particles.n: 500
  seed: 1
  run.strain: 5.0
  run.jam_test: standstill
  run.budget_cpu_minutes: 30.0
  integrator.step_rule: displacement
  observers:
    - {type: rheology, every: 0.1}
    - {type: loops, every: 0.1, max_order: 8}
    - {type: checkpoint, every: 0.5}
points:
  # phi 0.78, mu 10, sigma~ 30 (kn 3000, tau 0.0009524)
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30, models.linear_spring_contact.kn: 3000, models.linear_spring_contact.kt: 1500, integrator.springs: explicit, integrator.dt_max: 0.0009524}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30, models.linear_spring_contact.kn: 3000, models.linear_spring_contact.kt: 1500, integrator.springs: implicit, integrator.disp_max: 3.33e-4}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30, models.linear_spring_contact.kn: 9000, models.linear_spring_contact.kt: 4500, integrator.springs: implicit}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30, models.linear_spring_contact.kn: 30000, models.linear_spring_contact.kt: 15000, integrator.springs: implicit}
  # phi 0.79, mu 1, sigma~ 30 (kn 3000, tau 0.0009524)
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30, models.linear_spring_contact.kn: 3000, models.linear_spring_contact.kt: 1500, integrator.springs: explicit, integrator.dt_max: 0.0009524}
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30, models.linear_spring_contact.kn: 3000, models.linear_spring_contact.kt: 1500, integrator.springs: implicit, integrator.disp_max: 3.33e-4}
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30, models.linear_spring_contact.kn: 9000, models.linear_spring_contact.kt: 4500, integrator.springs: implicit}
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30, models.linear_spring_contact.kn: 30000, models.linear_spring_contact.kt: 15000, integrator.springs: implicit}
  # the sigma~ 100 states run under the slip-reversal bound, as their jamming-line
  # points do (integrator.reversal_floor 1e-4, PHYSICS.md §8.9). Their explicit check
  # is a continuation of the jam (benchmarks/jam_continuation.py --springs explicit
  # from the jamming-line point's last checkpoint), not a run from strain 0: capped
  # explicit springs cost about 90 CPU-minutes per strain unit at sigma~ 30 (3.3x more
  # at sigma~ 100), so within the 30-minute budget they end before the jam strain.
  # phi 0.78, mu 1, sigma~ 100 (kn 10000, tau 0.0002857)
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 10000, models.linear_spring_contact.kt: 5000, integrator.springs: implicit, integrator.disp_max: 3.33e-4, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 30000, models.linear_spring_contact.kt: 15000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 100000, models.linear_spring_contact.kt: 50000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
  # phi 0.79, mu 1, sigma~ 100 (kn 10000, tau 0.0002857)
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 10000, models.linear_spring_contact.kt: 5000, integrator.springs: implicit, integrator.disp_max: 3.33e-4, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 30000, models.linear_spring_contact.kt: 15000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, models.linear_spring_contact.kn: 100000, models.linear_spring_contact.kt: 50000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 10, sigma~ 100 (kn 10000, tau 0.0002857)
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, models.linear_spring_contact.kn: 10000, models.linear_spring_contact.kt: 5000, integrator.springs: implicit, integrator.disp_max: 3.33e-4, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, models.linear_spring_contact.kn: 30000, models.linear_spring_contact.kt: 15000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
  - {particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, models.linear_spring_contact.kn: 100000, models.linear_spring_contact.kt: 50000, integrator.springs: implicit, integrator.reversal_floor: 1.0e-4}
analysis:
  transient: 1.0
  blocks: 8
