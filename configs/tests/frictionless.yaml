# Frictionless, rate-controlled scene with the contact dashpot: drag + normal
# springs + implicit dashpot (sparse solve), no tangential springs carried.
schema_version: 1
name: frictionless
seed: 4
particles:
  n: 250
  area_fraction: 0.70
control:
  type: rate
  shear_rate: 1.0
models:
  - type: stokes_drag
  - type: linear_spring_contact
    kn: 2000.0
    dashpot:
      relaxation_time: 1.0e-3
run:
  strain: 0.05
observers:
  - type: rheology
    every: 0.01
