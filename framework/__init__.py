"""loopdem's engine: state, box, neighbours, solver, control, integrators, Simulation."""
