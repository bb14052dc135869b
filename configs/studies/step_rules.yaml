# The relative step rule (PHYSICS.md §8.7) against the displacement rule and the
# error-controlled step, in the thickened states (docs/accuracy-and-speed.md, section
# 10): the seed scene at N = 500, kn = max(1e3, 100 sigma~), kt = kn / 2, implicit
# springs (the reference: explicit, dt <= tau), 6 strain units from the same packing, the first discarded, 10 blocks of
# 0.5. The capped explicit references and implicit disp_max 1e-3 / 3e-3 / error 1e-4
# of the same scenes are those of configs/studies/implicit_springs.yaml (section 6,
# docs/figures/implicit_springs.csv); this study adds the relative rule at three
# tolerances and the error control at 3e-4, and all settings at phi 0.77, sigma~ 100.
# The decisive scenes come first. A committed store, so a fresh clone continues it:
#   OMP_THREAD_LIMIT=1 OPENBLAS_NUM_THREADS=1 loopdem sweep configs/studies/step_rules.yaml \
#     --out runs/step_rules --workers 1
#   python -m benchmarks.step_rules study runs/step_rules
schema_version: 1
name: step_rules
base: ../seed_base.yaml
store: ../../docs/sweeps/step-rules
set:
  particles.n: 500
  run.strain: 6.0
  observers:
    - {type: rheology, every: 0.1}
    - {type: loops, every: 0.1, max_order: 8}
    - {type: checkpoint, every: 1.0}
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
points:
  # phi 0.78, mu 1, sigma~ 30 and mu 10, sigma~ 10: the thickened states
  - {integrator.springs: implicit, control.stress: 30.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, control.stress: 30.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.2}
  - {integrator.springs: implicit, control.stress: 30.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, control.stress: 30.0, integrator.error_tolerance: 3.0e-4}
  - {integrator.springs: implicit, models.linear_spring_contact.friction.mu: 10.0, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, models.linear_spring_contact.friction.mu: 10.0, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.2}
  - {integrator.springs: implicit, models.linear_spring_contact.friction.mu: 10.0, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, models.linear_spring_contact.friction.mu: 10.0, control.stress: 10.0, integrator.error_tolerance: 3.0e-4}
  # phi 0.78, mu 1, sigma~ 10
  - {integrator.springs: implicit, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.2}
  - {integrator.springs: implicit, control.stress: 10.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, control.stress: 10.0, integrator.error_tolerance: 3.0e-4}
  # today's setting for thickened states (implicit, disp_max 1e-3) with its CPU time
  # measured in this study, at the two thickened scenes
  - {integrator.springs: implicit, control.stress: 30.0}
  - {integrator.springs: implicit, models.linear_spring_contact.friction.mu: 10.0, control.stress: 10.0}
  # phi 0.78, mu 1 at sigma~ 3 and 0.3: no slower than today below the thickened states
  - {integrator.springs: implicit, control.stress: 3.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, control.stress: 3.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.2}
  - {integrator.springs: implicit, control.stress: 3.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, control.stress: 0.3, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, control.stress: 0.3, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, control.stress: 0.3}
  # phi 0.77, mu 1, sigma~ 100: every setting, and the capped explicit reference
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.1}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.2}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.step_rule: relative, integrator.relative_tolerance: 0.4}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.disp_max: 3.0e-3}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.error_tolerance: 1.0e-4}
  - {integrator.springs: implicit, particles.area_fraction: 0.77, control.stress: 100.0, integrator.error_tolerance: 3.0e-4}
  - {particles.area_fraction: 0.77, control.stress: 100.0, integrator.springs: explicit, integrator.dt_max: 2.857e-4}
analysis:
  transient: 1.0
  blocks: 10
