# Lai, Zhang & Wu (2011), Table 1: three-link arm, passive second joint, vertical plane.
name: lai2011_table1
description: Lai 2011 Table 1 (human-proportioned links), joint 2 passive, g = 9.8
links:                      # base to tip; SI units
  - {mass: 1.285, length: 0.34, com: 0.17, inertia: 0.01218}
  - {mass: 5.686, length: 0.29, com: 0.145, inertia: 0.03985}
  - {mass: 2.162, length: 0.52, com: 0.26, inertia: 0.04781}
passive_joints: [2]         # 1-based
gravity: 9.8                # 0 for a horizontal plane
torque_limits: [30, 0, 40]  # N m per joint; the paper's claimed peaks |tau1| < 30, |tau3| < 40
