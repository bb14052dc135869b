# The seed's mu sweep at N = 2000 over 40 strain units (the settings of
# seed_phi-n2000.yaml) at phi = 0.78; the mu = 1 points are those of seed_phi-n2000
# (the same scenes: the shared store runs them once). For a cluster:
#   loopdem sweep configs/sweeps/seed_mu-n2000.yaml --out /scratch/me/seed_mu-n2000 --scheduler tcp://HOST:8786
schema_version: 1
name: seed_mu-n2000
base: ../seed_base.yaml
store: ../../docs/sweeps/seed-n2000
set:
  particles.n: 2000
  run.strain: 40.0
  integrator.springs: implicit
  # the jam test on the state at every point (PHYSICS.md §8.8), no per-point threshold;
  # a point that neither flows nor stands still within a day of CPU ends
  # `undecided (creeping)` with its last numbers (docs/reproduction.md, "Running the full seed")
  run.jam_test: standstill
  run.budget_cpu_minutes: 1440.0
  observers:
    - {type: rheology, every: 0.1}
    - {type: loops, every: 0.1, max_order: 8}
    - {type: checkpoint, every: 1.0}
grid:
  models.linear_spring_contact.friction.mu: [0.1, 0.3, 0.5, 1.0, 10.0]
  control.stress: [0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
analysis:
  transient: 5.0
  blocks: 10
