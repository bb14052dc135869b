# Frictionless suspension under imposed shear rate: Stokes drag, tangential
# lubrication, normal springs with the contact dashpot, no friction (no tangential
# springs are carried). phi = 0.70, gd = 1 gd0, 5 strain units. The slow physics
# test of eta_r (tests/test_rheology_physics.py) runs this scene.
schema_version: 1
name: frictionless_rate
seed: 2
particles:
  n: 500
  area_fraction: 0.70
control:
  type: rate
  shear_rate: 1.0
models:
  - type: stokes_drag
  - type: lubrication
  - type: linear_spring_contact
    kn: 2000.0
    dashpot:
      relaxation_time: 1.0e-3
      tangential: false
integrator:
  type: euler
  disp_max: 1.0e-3
run:
  strain: 5.0
observers:
  - type: rheology
    every: 0.05
