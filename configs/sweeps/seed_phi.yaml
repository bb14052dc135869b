# The seed's packing-fraction sweep (D'Amico, Tu & Singh, Figs. 3-6, S1, S2a, S5):
# mu = 1, phi = 0.76 .. 0.79, sigma~ from 0.1 to 100 (12 values, about log-spaced,
# with the stresses the paper names: 0.1, 0.3, 1, 2, 5, 100), N = 1000, 40 strain
# units sampled every 0.1 (the base scene). kn grows with the stress (README,
# "Choosing kn and kt"): kn = max(1e3, 100 sigma~) F0/a, kt = kn / 2.
#
# Cost: 48 points x 40 strain x ~1.7e4 steps x ~7.5 ms at N = 1000 = about 70 core
# hours; run it on a cluster (README, "Sweeps and figures"):
#   loopdem sweep configs/sweeps/seed_phi.yaml --out runs/seed_phi --scheduler tcp://HOST:8786
schema_version: 1
name: seed_phi
base: ../seed_base.yaml
grid:
  particles.area_fraction: [0.76, 0.77, 0.78, 0.79]
  control.stress: [0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
analysis:
  transient: 5.0   # strain; PHYSICS.md §9 suggests 5-10, check eta_r_drift in the table
  blocks: 8
