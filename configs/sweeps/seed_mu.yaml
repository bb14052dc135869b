# The seed's friction sweep (D'Amico, Tu & Singh, Figs. 7, 8, S2b, S6, and with
# seed_phi.yaml Figs. 9 and S7): phi = 0.78, mu = 0.1, 0.3, 0.5, 1, 10, the stresses
# of seed_phi.yaml, N = 1000, 40 strain units (the base scene); kn = max(1e3, 100 sigma~).
#
# Cost: 60 points, about 90 core hours at N = 1000; run it on a cluster.
schema_version: 1
name: seed_mu
base: ../seed_base.yaml
grid:
  models.linear_spring_contact.friction.mu: [0.1, 0.3, 0.5, 1.0, 10.0]
  control.stress: [0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0]
derived:
  models.linear_spring_contact.kn: "max(1e3, 100 * {control.stress})"
  models.linear_spring_contact.kt: "{models.linear_spring_contact.kn} / 2"
analysis:
  transient: 5.0
  blocks: 8
