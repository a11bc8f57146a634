"""``torque_limited``: a swing-up + balance controller that plans within the actuator limits.

Why not the printed law
-----------------------
Lai 2011 swings up with tau1 = -eta2 x4 (E - E0) (eq. (19)) once link 3 is straight (eqs. (10),
(13)), and catches with LQR (eqs. (21)-(24)) inside the fixed lambda box (eq. (8)). Measured
(docs/torque-limited.md): with the printed rho1 = 1e-4, rho2 = 1e-6 the posture phase never
ends (x3 obeys x3'' = -x3 - eta1 x3', a decay rate of eta1 / 2 = 0.029 1/s), and eq. (19) at
E - E0 = -96 J (Table 1, hanging) asks for 480 |x4| N m, sixteen times the 30 N m limit. A
saturated energy pump with a link-1 regulation term (Fantoni-Lozano-Spong style, V = kE/2
(E - E0)^2 + kD/2 x4^2 + kP/2 x1^2, link 3 held by eq. (13)) failed in our exploration too:
with tau1 clipped at 30 N m link 1 is not held near the upright against the swinging links
2+3 (a rough estimate of the reaction torque is about 50 N m), the motion stays irregular on
the E ~ E0 surface, and none of 4 starts x 3 gain settings was caught within 40 s.
The saturated pump alone *does* reach E0 within about 2 s; what is missing is the
coordination that brings all three links to the upright at once.

Design (three modes, named as the paper's regions so that episode summaries line up)
------------------------------------------------------------------------------------
``posture``  Bring the arm to the hanging rest x_h = [pi, 0, 0, 0, 0, 0] with an LQR designed
             on the linearization about x_h (u = -K_h (x - x_h), wrapped angles, clipped). This
             replaces the paper's sub-area Sigma11 (it straightens link 3 *and* removes the
             swing of the passive link, which the swing-up plan needs).
``pumping``  Track one swing-up trajectory (x*(t), u*(t)), t in [0, T], planned offline from
             x_h to the upright by direct (multiple-shooting) collocation with |u*| <= margin
             * limits, by time-varying LQR: u = u*(t) - K(t) (x - x*(t)). The initial guess of
             the planner is the paper's own structure: eq. (13) (stiffened) for tau3 and the
             saturated energy pump eq. (19) for tau1, which reaches E0 in about 2 s; the
             collocation turns its closest pass by the upright into an exact arrival.
``balance``  LQR about the upright (eqs. (21)-(24), A, B from ``ArmModel.linearize``), entered
             when the cost-to-go x^T P x <= c, with c the largest level set verified by
             simulation of the *saturated* closed loop (``estimate_roa_level``), or at the end
             of the plan. It is left (back to ``posture``) only if x^T P x > exit_factor * c.

Every command is clipped at the limits by the controller itself (the plant saturating too is
harmless), the plan keeps (1 - margin) of each limit for the feedback. The hanging rest needs
no special kick: it *is* the start of the plan. The law is deterministic (no randomness).

Modules, one concern each, in import order: :mod:`.dynamics` (the planner's batched,
complex-safe RK4), :mod:`.collocation`, :mod:`.lqr` (balance, hanging and time-varying LQR),
:mod:`.store` (shipped and cached plans: lookup, cache, no-plan markers), :mod:`.design` (the
planner, the region-of-attraction estimate and the acceptance flight), :mod:`.parameters`
(defaults and checks) and :mod:`.law` (the controller, its batch law, the plan it flies).
"""


from .law import MODES, LawPlan, TorqueLimitedBatch, TorqueLimitedController, law_plan_for

__all__ = ["MODES", "LawPlan", "TorqueLimitedBatch", "TorqueLimitedController", "law_plan_for"]
