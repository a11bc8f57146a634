# Chen, Yu, Zhang & Su (2007), Table 1: 3R arm in a horizontal plane, link 3 a flexible
# aluminium beam. The paper gives masses and lengths only; the rigid model assumes uniform
# links (com = length / 2, inertia = mass * length^2 / 12) -- an assumption, not paper data.
# Passive joint 3 (the paper's RR(R-bar) case, its first example); the analysis varies it.
name: chen2007_table1
description: Chen 2007 Table 1, horizontal plane, flexible link 3 (assumed modes)
links:
  - {mass: 1.0, length: 0.5, com: 0.25, inertia: 0.0208333333333333}
  - {mass: 1.0, length: 0.5, com: 0.25, inertia: 0.0208333333333333}
  - mass: 0.1
    length: 0.5
    com: 0.25
    inertia: 0.00208333333333333
    flexible:
      youngs_modulus: 6.77e10     # Pa (0.677e5 MPa)
      area_moment: 6.1728e-12     # m^4 (6.1728 mm^4 = b h^3 / 12)
      width: 0.0741               # m (b = 74.1 mm)
      thickness: 0.001            # m (h = 1 mm)
      linear_density: 0.2         # kg/m (= mass / length; aluminium 2700 kg/m^3 * b * h = 0.200)
      modes: 1
passive_joints: [3]
gravity: 0.0
