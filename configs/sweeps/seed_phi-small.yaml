# seed_phi.yaml cut down for 2 cores: N = 200, 7 strain units (the first discarded),
# 8 stresses (the paper's 0.1, 0.3, 1, 2, 5, 100 and 10, 30). Measured here: 1.2-1.9 ms
# per step at N = 200 on an idle core, 1.0-2.7e4 steps per strain unit up to phi = 0.78
# and sigma~ = 10, i.e. 15-50 s per strain unit per point, about an hour for the sweep
# on two idle cores. In the thickened states at phi >= 0.78, sigma~ >= 30 a small
# system spends long stretches nearly jammed and needs ~1.5e5 steps per strain unit:
# cap those points (docs/reproduction.md):
#   loopdem sweep configs/sweeps/seed_phi-small.yaml --out runs/seed_phi-small --point-walltime 25:00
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
  transient: 1.0   # the 1-2 strain window agrees with the later ones within their scatter
  blocks: 5
