# The seed paper's claim that its law is robust against link stiffness, checked with the certificate:
# System I's link EI over four decades (5 to 5e4 N m^2, Table 1's 500 in the middle) at fixed gains,
# the robust law on its converged plant and the paper's law on its truncated plant, side by side.
# Run:  vdcgraph sweep sweeps/system1_stiffness.yaml      (format: docs/sweeps.md)
schema_version: 1
name: system1_stiffness
description: "System I: EI over four decades at fixed gains, robust law (converged plant) and paper law (truncated plant)"

robot:
  robust: system1_robust   # series propagation, filtered dampers; 20 elements, all modes, zeta 0.002
  paper: paper_system1     # the printed law (marching); rigid + 3 flexible modes, zeta 0

grid:
  link.EI: {logspace: [5, 5.0e4, 161]}   # [N m^2] 40 points a decade (the paper law's stable band is narrow); model and plant both

compute:
  stability: {modes: 3}
