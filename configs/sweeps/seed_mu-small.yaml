# seed_mu.yaml cut down for 2 cores: N = 200, 7 strain units (the first discarded), the
# 8 stresses of seed_phi-small.yaml (see its cost note), and mu = 0.1, 1, 10 (0.3 and
# 0.5 left out for time: the seed's claims compare 0.1 with 10). The mu = 1 points are
# those of seed_phi-small.yaml at phi = 0.78 (same scenes, same ids' hashes): copy their
# point folders under the mu1_* ids and they are skipped. Run here with an 8-minute cap
# per point (points that reach it are averaged over the strain reached, marked truncated):
#   loopdem sweep configs/sweeps/seed_mu-small.yaml --out runs/seed_mu-small --point-walltime 8:00
schema_version: 1
name: seed_mu-small
base: ../seed_base.yaml
set:
  particles.n: 200
  run.strain: 7.0
grid:
  models.linear_spring_contact.friction.mu: [0.1, 1.0, 10.0]
  control.stress: [0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
analysis:
  transient: 1.0
  blocks: 5
