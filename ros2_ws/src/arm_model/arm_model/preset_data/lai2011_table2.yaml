# Lai, Zhang & Wu (2011), Table 2: the reduced (laboratory-sized) parameters.
name: lai2011_table2
description: Lai 2011 Table 2 (reduced links), joint 2 passive, g = 9.8
links:
  - {mass: 0.22, length: 0.17, com: 0.085, inertia: 0.00053}
  - {mass: 1.1, length: 0.15, com: 0.075, inertia: 0.0021}
  - {mass: 0.34, length: 0.26, com: 0.13, inertia: 0.0022}
passive_joints: [2]
gravity: 9.8
