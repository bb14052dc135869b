# seed_phi.yaml cut to about an hour on 2 cores: N = 200, 7 strain units (2 discarded),
# 8 stresses (the paper's 0.1, 0.3, 1, 2, 5, 100 and 10, 30). Measured here: 1.2-1.9 ms
# per step at N = 200 and 1.0-2.5e4 steps per strain unit (more at phi = 0.79 and
# around the thickening stress), i.e. 15-45 s per strain unit per point on one core.
#   loopdem sweep configs/sweeps/seed_phi-small.yaml --out runs/seed_phi-small
schema_version: 1
name: seed_phi-small
base: ../seed_base.yaml
set:
  particles.n: 200
  run.strain: 7.0
grid:
  particles.area_fraction: [0.76, 0.77, 0.78, 0.79]
  control.stress: [0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
analysis:
  transient: 2.0
  blocks: 5
