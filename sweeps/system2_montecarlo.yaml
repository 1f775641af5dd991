# Robustness of System II to an uncertain plant: 200 random plants around the controller's model
# (plant EI x0.8 to x1.25, rho x0.9 to x1.1, modal damping 5e-4 to 1e-2), the same 200 plants for the
# robust law and the paper's law. Per point: the stability certificate and an 8 s run of the move.
# Run:  vdcgraph sweep sweeps/system2_montecarlo.yaml     (format: docs/sweeps.md)
schema_version: 1
name: system2_montecarlo
description: "System II: 200 random plants (EI x0.8-1.25, rho x0.9-1.1, zeta 5e-4-1e-2), robust and paper laws"

robot:
  robust: system2_robust
  paper: paper_system2

samples:
  count: 200
  seed: 2008
  parameters:
    plant.EI_scale: {log_uniform: [0.8, 1.25]}   # plant EI / model EI (symmetric in log: 1/1.25 = 0.8)
    plant.rho_scale: {uniform: [0.9, 1.1]}       # plant rho / model rho
    plant.zeta: {log_uniform: [5.0e-4, 1.0e-2]}  # modal damping ratio of every flexible mode

compute:
  stability: {modes: 3}
  simulate: {duration: 8.0}   # [s] the 5 s move and 3 s of settling
