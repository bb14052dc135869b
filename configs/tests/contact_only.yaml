# Contact-only scene (no lubrication, no dashpot): drag + springs + CLM under
# stress control. R_FU stays diagonal: no sparse matrix is ever built.
schema_version: 1
name: contact_only
seed: 3
particles:
  n: 250
  area_fraction: 0.78
control:
  type: stress
  stress: 10.0
models:
  - type: stokes_drag
  - type: linear_spring_contact
    kn: 2000.0
    kt: 1000.0
    friction:
      type: critical_load
      mu: 1.0
run:
  strain: 0.05
observers:
  - type: rheology
    every: 0.01
