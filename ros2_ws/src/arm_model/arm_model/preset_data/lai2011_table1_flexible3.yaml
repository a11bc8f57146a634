# Lai, Zhang & Wu (2011) Table 1 with link 3 a flexible aluminium beam (issue 19). Paper data:
# links 1-2 (mass, length, com, inertia), link 3's mass 2.162 kg and length 0.52 m, joint 2
# passive, g = 9.8, the torque limits. Everything under link 3's `flexible` is an assumption
# of this project (Lai's link 3 is rigid):
# - E = 6.77e10 Pa: aluminium, the value of Chen 2007 Table 1.
# - EI chosen for a first clamped-free frequency of 6.0 Hz ((1.875104^2 / 2 pi)
#   sqrt(EI / (rho l^4)), rho = 2.162 / 0.52 = 4.158 kg/m), inside the band the swing-up drives
#   (pumping near the pendulum frequency, the posture law's unit-frequency oscillator, the
#   balance LQR and its torque steps). A solid aluminium link of 2.162 kg would be ~1540 mm^2
#   in section (a 39 mm square bar: ~116 Hz, rigid for this purpose), so the bending section
#   is a thin strip, 50 mm x 5 mm (I = b h^3 / 12 = 520.8 mm^4, EI = 35.26 N m^2, 0.351 kg of
#   aluminium), carrying 1.811 kg of non-structural mass (e.g. clamped blocks at close
#   spacing) smeared along it: linear_density is the total, and it keeps Lai's link mass.
# - Why 6 Hz and not lower: with a 3.8 mm strip (4.0 Hz) Lai's posture law, designed on the
#   rigid arm and fed the encoder angles, destabilizes the mode (tip deflection 10 cm after
#   2 s, growing); with this strip it stays stable and the mode is visibly excited (peak tip
#   deflection 4.8 mm over 30 s, all in Lai's posture phase, which it then never leaves:
#   bench/explore_vibration_decay.py --swingup).
# - Consequences: static tip sag under gravity with the link horizontal rho g l^4 / (8 EI)
#   = 1.1 cm (2 % of l, small-deflection kinematics hold); at the upright the self-weight is
#   2.1 % of the buckling load 7.837 EI / l^2 of a cantilever (the model's first-order gravity
#   potential omits this geometric softening, about -1 % on the first frequency there).
# - Link 3 is clamped at joint 3 (active; Chen 2007 sec. 4.2 rule): clamped-free modes, one mode.
#   com/inertia of link 3 are those of the uniform beam (l / 2, m l^2 / 12 = 0.04872 kg m^2;
#   Lai prints 0.04781): the beam's distributed mass defines the link inertia.
name: lai2011_table1_flexible3
description: Lai 2011 Table 1, joint 2 passive, g = 9.8, link 3 a flexible aluminium beam (6.0 Hz clamped)
links:
  - {mass: 1.285, length: 0.34, com: 0.17, inertia: 0.01218}
  - {mass: 5.686, length: 0.29, com: 0.145, inertia: 0.03985}
  - mass: 2.162
    length: 0.52
    com: 0.26
    inertia: 0.0487183           # m l^2 / 12 (uniform beam; unused by the flexible model)
    flexible:
      youngs_modulus: 6.77e10    # Pa (aluminium, as Chen 2007 Table 1)
      area_moment: 5.20833e-10   # m^4 = 0.050 * 0.005^3 / 12
      width: 0.050               # m, strip width (out of the plane of motion)
      thickness: 0.005           # m, in the plane of motion
      linear_density: 4.157692   # kg/m = 2.162 / 0.52 (aluminium strip + smeared added mass)
      modes: 1
passive_joints: [2]
gravity: 9.8
torque_limits: [30, 0, 40]       # N m, as lai2011_table1
