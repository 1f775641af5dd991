# A stability map of System I's robust law: link stiffness against the plant's modal damping, at
# fixed gains. The law's stability rests on the plant's own damping; the map shows how much it needs.
# Run:  vdcgraph sweep sweeps/system1_map.yaml            (format: docs/sweeps.md)
schema_version: 1
name: system1_map
description: "System I, robust law: stability over link EI x plant modal damping at fixed gains"

robot: system1_robust

grid:
  link.EI: {logspace: [5, 5.0e4, 25]}        # [N m^2]
  plant.zeta: {logspace: [1.0e-4, 1.0e-1, 19]}   # modal damping ratio of every flexible mode

compute: [stability]
