# The seed's mu sweep at N = 500 (the settings of seed_phi-n500.yaml) at phi = 0.78; the
# mu = 1 points are the phi = 0.78 points of seed_phi-n500 (the same scenes: they run once,
# the shared store finds them by their scene hash).
#   loopdem sweep configs/sweeps/seed_mu-n500.yaml --out runs/seed_mu-n500 --workers 2
schema_version: 1
name: seed_mu-n500
base: ../seed_base.yaml
store: ../../docs/sweeps/seed-n500
set:
  particles.n: 500
  run.strain: 20.0
  integrator.springs: implicit
  integrator.step_rule: displacement  # pinned: the store's points ran with disp_max 1e-3
  observers:  # the seed's sampling, and a checkpoint per strain unit (a killed point resumes)
    - {type: rheology, every: 0.1}
    - {type: loops, every: 0.1, max_order: 8}
    - {type: checkpoint, every: 1.0}
grid:
  models.linear_spring_contact.friction.mu: [0.1, 0.3, 0.5, 1.0, 10.0]
  control.stress: [0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
  # This threshold is the test the committed store was run with, and part of the ids of
  # its four 1e5 points: it stays, so that every stored id stays. It is superseded, not
  # reused: the state-based test (run.jam_test: standstill, PHYSICS.md §8.8) re-judged the
  # five stopped points (benchmarks/jam_rejudge.py, docs/figures/jam_rejudge-n500.csv), and
  # new sweeps set it for every point, with a budget (run.budget_cpu_minutes) after which
  # a point ends `undecided (creeping)`. Setting it here would re-id all 64 points.
  # The jam test: mean eta_r over 0.01 strain above 1e7 (the default) everywhere but at
  # mu = 10, sigma~ >= 30, where the states creep at eta_r 2e5-7e5 (1e7 would take
  # core-weeks to decide them) and count as jammed above 1e5. On every other point the
  # two thresholds decide alike: no flowing point's viscosity, between samples or at
  # one, came within 6 times of 1e5 (docs/reproduction.md, "Jamming at N = 500").
  run.jam_viscosity: "1e5 if min({models.linear_spring_contact.friction.mu} - 5, {control.stress} - 20) > 0 else 1e7"
analysis:
  transient: 2.0
  blocks: 10
