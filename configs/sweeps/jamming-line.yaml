# The jamming line at N = 1000 and 2000 (docs/reproduction.md, "The jamming line at
# N = 1000 and 2000"): the states where the N = 500 sweep stopped, and the flowing
# states next to them, at N = 500 (three packing seeds), 1000 (two) and 2000 (one).
# The settings are the thickened-state winner of docs/accuracy-and-speed.md section 10
# (implicit springs, disp_max 1e-3, the displacement step rule) and the physics of the
# N = 500 sweeps (kn = max(1e3, 100 sigma~), kt = kn / 2). Every point is judged by the
# standstill jam test (PHYSICS.md §8.8), no per-point threshold, and stops as
# `undecided (creeping)` when its CPU budget (0.06 CPU-minutes per particle: 30, 60 and
# 120 at N = 500, 1000, 2000; the segments before a resume count) is spent first.
# The states after the first two also run under the slip-reversal bound
# (integrator.reversal_floor 1e-4, PHYSICS.md §8.9), added when the first two states
# showed still states held undecided by a period-2 swing of a sliding contact.
# Strain: 5 units at N = 500 and 1000, 3 at N = 2000. The decisive cells come first
# (state by state, the real N = 500 jam first); a committed store with the
# in-progress checkpoints of long points, so a fresh clone continues where this stopped:
#   OMP_THREAD_LIMIT=1 OPENBLAS_NUM_THREADS=1 loopdem sweep configs/sweeps/jamming-line.yaml \
#     --out runs/jamming-line --workers 2
schema_version: 1
name: jamming-line
base: ../seed_base.yaml
store: ../../docs/sweeps/jamming-line
set:
  integrator.springs: implicit
  integrator.step_rule: displacement
  run.jam_test: standstill
  observers:
    - {type: rheology, every: 0.1}
    - {type: loops, every: 0.1, max_order: 8}
    - {type: checkpoint, every: 0.5}
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
  run.strain: "5.0 if {particles.n} < 2000 else 3.0"
  run.budget_cpu_minutes: "0.06 * {particles.n}"
points:
  # phi 0.78, mu 10, sigma~ 30: jammed at N = 500 in the seed-n500 store
  - {particles.n: 500, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  - {particles.n: 500, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  - {particles.n: 500, seed: 3, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
  # phi 0.79, mu 1, sigma~ 30: jammed at N = 500 in the seed-n500 store
  - {particles.n: 500, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  - {particles.n: 500, seed: 2, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  - {particles.n: 500, seed: 3, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 30}
  # From here on every point runs under the slip-reversal bound (PHYSICS.md §8.9), which
  # the points above did not have: a sliding contact's force may not flip within one
  # step, so a still state is not held undecided by a period-2 swing of that force.
  # Each state's cells share one step rule; the undecided points above are judged
  # again from their last checkpoints with the bound (docs/reproduction.md).
  # phi 0.78, mu 1, sigma~ 100: jammed at N = 500 in the seed-n500 store
  - {particles.n: 500, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 3, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  # phi 0.79, mu 1, sigma~ 100: jammed at N = 500 in the seed-n500 store
  - {particles.n: 500, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 2, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 3, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 10, sigma~ 100: jammed at N = 500 in the seed-n500 store
  - {particles.n: 500, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 500, seed: 3, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 1, sigma~ 30: flowed at N = 500
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 30, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 30, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 1, control.stress: 30, integrator.reversal_floor: 1.0e-4}
  # phi 0.79, mu 1, sigma~ 10: flowed at N = 500
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.79, models.linear_spring_contact.friction.mu: 1, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 10, sigma~ 10: flowed at N = 500
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 10, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 0.1, sigma~ 100: flowed at N = 500
  - {particles.n: 1000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 0.1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 1000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 0.1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  - {particles.n: 2000, seed: 1, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 0.1, control.stress: 100, integrator.reversal_floor: 1.0e-4}
  # phi 0.78, mu 10, sigma~ 30 at N = 2000, a second seed (after the first flowed through
  # 2.71 where every smaller run jammed): the run that could overturn that verdict.
  # The state's own step rule (no slip-reversal bound), so its cells share one rule.
  - {particles.n: 2000, seed: 2, particles.area_fraction: 0.78, models.linear_spring_contact.friction.mu: 10, control.stress: 30}
analysis:
  transient: 1.0
  blocks: 8
