"""Assumed-modes model of a planar N-link arm with flexible links (Chen 2007 sections 2, 4, 5).

Call forms::

    model = FlexibleArmModel.from_preset("chen2007_table1")   # or FlexibleArmModel(params)
    model.n, model.n_flexible, model.n_coordinates            # N joints, l modes, N + l
    model.active_index, model.passive_index, model.flexible_index   # positions in q
    D = model.mass_matrix(q)          # q: (..., N) or (..., N + l) -> (..., N+l, N+l)
    blocks = model.partition(q)       # Chen 2007 eq. (1): blocks.aa, .ap, .af, ..., .ff
    M = blocks.eliminate_passive()    # Chen 2007 eq. (10): (m + l) square, order [a, f]
    model.stiffness                   # K_f (l, l), diagonal
    model.natural_frequencies()       # beam frequencies (l,), rad/s; ..._hz() in Hz
    model.vibration_frequencies(q, locked="none")   # coupled arm frequencies, rad/s
    model.torque_map()                # (N+l, N): generalized forces Q = torque_map @ tau
    alpha = model.encoder_angles(q)   # (..., N): what an encoder at each joint reads
    q_r = model.joint_coordinates(alpha, q_f)        # inverse: encoder angles -> q_r
    model.kinetic_energy(q, dq); model.elastic_energy(q); model.potential_energy(q)
    model.energy(q, dq)               # kinetic + elastic + gravity
    model.bias(q, dq); model.gravity_force(q); model.damping_force(dq)
    model.forward_dynamics(q, dq, tau)        # for simulation (D = D(q_r)), ddq (..., N+l)
    A, B = model.linearize(q_eq, tau_eq)      # about a rest point, x = [q, dq]
    damped = FlexibleArmModel(params, modal_damping=[0.01])  # zeta per mode, default 0
    model.point_position(q, link, x)  # deflected points of a link, (..., len(x), 2)
    other = model.with_passive([2])   # boundary conditions follow the new passive joints
    params5 = all_flexible(params)    # section 5: every link flexible, one mode each

Generalized coordinates (Chen 2007 eq. (1)): q = [q_r, q_f]. q_r are the N joint angles of
the rigid model (q1 from the upward vertical, q2..qN relative, as in ``arm_model.rigid``);
q_f = [delta_{i,1..k_i}] are the modal amplitudes of the flexible links, ordered from the base
(Chen 2007 section 4.3). Link i's points are r(x) = o_i + x e(theta_i) + w_i(x) n(theta_i),
with e = (-sin theta, cos theta) along the undeformed reference axis (x = 0 at the joint),
n = de/dtheta, and w_i = sum_k phi_ik(x) delta_ik (shapes and normalization in
``arm_model.beam``; default ``"tip"``: delta_ik is the tip deflection of mode k in m).

Reference axis and joint angles. The reference axis of a clamped-free link is its root
tangent (w(0) = w'(0) = 0); of a pinned-free link, the line about which the pinned modes are
defined (w(0) = w''(0) = 0). The joint angle q_{i+1} of the link after a flexible link i is
measured, by default (``joint_reference="tip"``), from the **tip tangent** of link i:
theta_{i+1} = theta_i + q_{i+1} + sum_k phi_ik'(l_i) delta_ik. That is what an encoder on a
motor mounted at the tip of link i reads, and it is the choice that makes Chen 2007 eq. (1)
hold as printed: the joint torque tau_{i+1} acts between the tip of link i and the root of
link i+1, so its virtual work is tau_{i+1} dq_{i+1} and the modal generalized force F_f is
zero. (This needs the root of each actuated link to be clamped -- phi'(0) = 0 -- which is
exactly the paper's rule: pinned-free only where the joint is passive and carries no torque.)
``joint_reference="axis"`` measures from the undeformed axis of link i instead (then
tau_{i+1} also loads the modes of link i). The choice changes D_rf and D_ff, never D_rr,
and only matters when a flexible link is followed by another link (the section-5 arm).

Encoder angles (what ``/joint_states`` publishes for a flexible arm). The encoder of joint j
reads alpha_j, the angle from the link-(j-1) side of the joint to the link-j side, each side
being the tangent of its beam's centre line at the joint (the tip tangent of link j-1 if it
is flexible, its axis if rigid; the base's upward vertical for j = 1), positive in the sense
of q, in the small-slope (Euler-Bernoulli) kinematics where a section's rotation is w':

    alpha_j = q_j + sum_k phi_jk'(0) delta_jk - (1 - c) sum_k phi_j-1,k'(l_j-1) delta_j-1,k,

c = 1 for ``joint_reference="tip"``, 0 for ``"axis"``. So alpha = torque_map^T q: the
encoder angle is the coordinate through which the joint torque does work (the torque acts
between the same two sections). A clamped root has phi'(0) = 0, so with the tip convention
alpha_j = q_j on every active joint; on a pinned-free link (its joint passive) the encoder
also reads the root slope: alpha_j = q_j + sum_k phi_jk'(0) delta_jk, i.e. the angle of the
root tangent of link j relative to link j-1, while q_j is the angle of the line about which
the pinned modes are defined (Chen 2007 section 4.2). Locking a joint holds alpha_j.

Inertia (Chen 2007 section 4.1, assumption 2): D(q) is evaluated at q_f = 0, so it depends
only on q_r. With q_f = 0 the point velocity is v(x) = J(x) dq, and
D = sum_i int rho_i J_i(x)^T J_i(x) dx (flexible links; Euler-Bernoulli, no rotary inertia of
the cross-section) + m_i J_c^T J_c + J_i J_w^T J_w (rigid links). J_i(x) is linear in the
basis P(x) = [1, x, phi_i1(x), ..]: v(x) = do_i + n (x dtheta_i + sum_k phi_ik(x) ddelta_ik),
so the Gauss-Legendre quadrature of J^T J is done once, on int rho P P^T dx
(``BeamModes.gram``), and the configuration enters through cos(theta_a - theta_b) only. A
rigid link is the same formula with the basis Gram [[m, m lc], [m lc, J + m lc^2]], hence for
a uniform beam (m = rho l, lc = l / 2, J = m l^2 / 12) D_rr equals the rigid ArmModel's M.

For a flexible link, the beam data (linear density, length) define its inertia; the link's
``mass`` must agree with rho * l (within 1 %), and its ``com``/``inertia`` are not used.

Gravity (``params.gravity`` g along the downward vertical; 0 for Chen 2007's horizontal arm).
The potential of the distributed masses is V_g = g sum_i int rho_i y_i(x) dx (+ m_i y_c for a
rigid link), with the point heights y of the kinematics above:
y = o_i,y + x cos theta_i - w_i(x) sin theta_i. Written per link b, with A_b = (first mass
moment of link b about its joint) + l_b (mass beyond link b) and, for a flexible link,
s_bk = int rho phi_bk dx + (mass beyond b) phi_bk(l_b),

    V_g = g sum_b [A_b cos theta_b - (s_b . delta_b) sin theta_b].

It is kept to first order in q_f, as the kinetic energy is (assumption 2 of Chen 2007
section 4.1 freezes D at q_f = 0, i.e. drops O(q_f dq^2)): theta_b = theta_b^0 + sigma_b . q_f
(sigma_b = the upstream tip slopes of the tip convention, theta_b^0 = q_1 + .. + q_b), so

    V_g = g sum_b [A_b cos theta_b^0 - (u_b . q_f) sin theta_b^0],  u_b = A_b sigma_b + s_b.

Kept exactly: the rigid potential (all orders in q_r; at q_f = 0 it is Lai 2011 eq. (3) of
the rigid-equivalent arm) and every term linear in q_f (the weight of each beam and of
everything beyond it loading its modes, and the tilt of downstream links by upstream tip
slopes). Dropped: O(g q_f^2), i.e. the geometric (buckling) stiffness of a beam under axial
gravity load and the axial foreshortening of a bent beam, which these linear
small-deflection kinematics cannot represent anyway (same order as the O(q_f dq^2) terms that
assumption 2 drops). When only the last link is flexible (sigma = 0) the potential of the
stated kinematics is linear in q_f, so it is exact. The Lagrangian
T(q_r, dq) - 1/2 q_f^T K_f q_f - V_g(q) then conserves T + V_e + V_g (tested).

Modal damping (optional, default 0): each mode k of a flexible link gets the viscous force
-c_k ddelta_k with c_k = 2 zeta_k omega_k m_k, where omega_k is that beam's own natural
frequency under its boundary condition (``natural_frequencies``), m_k = int rho phi_k^2 dx
its modal mass in the normalization's units (m / 4 for a tip-normalized clamped-free mode),
so that m_k omega_k^2 = K_f,kk and zeta_k is the damping ratio of the beam mode alone (on a
fixed clamp or pin). ``modal_damping`` is one ratio per mode in q_f order, or one for all.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .beam import BeamModes, Boundary, Normalization, boundary_for_joint, check_boundary
from .errors import ParameterError, StateError
from .parameters import ArmParameters, FlexibleLink, Link
from .presets import load_model_source, load_preset

Array = NDArray[np.float64]
JointReference = Literal["tip", "axis"]
Locked = Literal["all", "active", "none"]

# Relative tolerance between a flexible link's mass and rho * l.
_MASS_TOLERANCE = 0.01


@dataclass(frozen=True)
class DynamicsCoefficients:
    """The configuration-independent data of ``FlexibleArmModel.forward_dynamics`` in the
    pair form a compiled kernel evaluates (``arm_model.flexible_step``):
    D(q_r) = base + sum_p cos(theta_pa[p] - theta_pb[p]) pair[p] (pa < pb), Q = torque_map @ tau,
    stiffness = diag K_f (l,), damping = [joint friction, c_k] (N+l,), V_g = sum_b
    [gravity_a[b] cos theta_b - (gravity_u[b] . q_f) sin theta_b] (both already times g)."""

    n: int
    pa: NDArray[np.int64]
    pb: NDArray[np.int64]
    pair: Array
    base: Array
    stiffness: Array
    damping: Array
    torque_map: Array
    gravity_a: Array
    gravity_u: Array


@dataclass(frozen=True)
class Partition:
    """The blocks of D(q) in Chen 2007 eq. (1); a = active, p = passive, f = flexible.

    Each block has the leading batch shape of q: e.g. ``aa`` is (..., m, m), ``pf`` is
    (..., N - m, l).
    """

    aa: Array
    ap: Array
    af: Array
    pa: Array
    pp: Array
    pf: Array
    fa: Array
    fp: Array
    ff: Array

    def eliminate_passive(self) -> Array:
        """Chen 2007 eq. (10): the inertia of eq. (9) in [q_a, q_f] after eliminating ddq_p.

        M_aa = D_aa - D_ap D_pp^-1 D_pa, M_af = D_af - D_ap D_pp^-1 D_pf,
        M_fa = D_fa - D_fp D_pp^-1 D_pa, M_ff = D_ff - D_fp D_pp^-1 D_pf. The paper prints
        M_fa with D_pf as the last factor; substituting eq. (8) gives D_pa (the printed form
        is not even l x m), and this M is the symmetric Schur complement. Shape (..., m+l, m+l).
        """
        left = np.concatenate([self.ap, self.fp], axis=-2)          # (..., m+l, p)
        right = np.concatenate([self.pa, self.pf], axis=-1)         # (..., p, m+l)
        top = np.concatenate([self.aa, self.af], axis=-1)
        bottom = np.concatenate([self.fa, self.ff], axis=-1)
        full = np.concatenate([top, bottom], axis=-2)
        return np.asarray(full - left @ np.linalg.solve(self.pp, right))


class FlexibleArmModel:
    """Planar N-link arm, some links Euler-Bernoulli beams (module docstring for the API)."""

    def __init__(self, params: ArmParameters, *, normalization: Normalization = "tip",
                 joint_reference: JointReference = "tip",
                 boundary_conditions: Mapping[int, str] | None = None,
                 quadrature_points: int | None = None,
                 modal_damping: float | Sequence[float] = 0.0) -> None:
        """Build the model; ``boundary_conditions`` ({link: boundary}, 1-based) overrides
        Chen 2007's rule (pinned-free iff the link's own joint is passive);
        ``modal_damping`` is zeta per mode in q_f order (or one value for all), >= 0."""
        flexible_links = tuple(i + 1 for i, k in enumerate(params.links) if k.flexible is not None)
        if not flexible_links:
            raise ParameterError(
                f"FlexibleArmModel needs at least one flexible link (links[i].flexible with "
                f"youngs_modulus, area_moment, linear_density); none of the {params.n} links "
                "has it -- use ArmModel for a rigid arm")
        if joint_reference not in ("tip", "axis"):
            raise ParameterError(f"joint_reference must be 'tip' or 'axis' "
                                 f"(got {joint_reference!r})")
        overrides = dict(boundary_conditions or {})
        for link_no, bc in overrides.items():
            if link_no not in flexible_links:
                raise ParameterError(f"boundary_conditions: link {link_no!r} is not a flexible "
                                     f"link (flexible links, 1-based: {list(flexible_links)})")
            check_boundary(bc, f"boundary_conditions[{link_no}]")
        self.params = params
        self.normalization: Normalization = normalization
        self.joint_reference: JointReference = joint_reference
        self._overrides = overrides
        self._quadrature_points = quadrature_points
        self.n = params.n
        self.passive_joints: tuple[int, ...] = tuple(sorted(params.passive_joints))
        self.active_joints: tuple[int, ...] = tuple(
            j for j in range(1, self.n + 1) if j not in self.passive_joints)
        self.flexible_links = flexible_links

        self.modes: dict[int, BeamModes] = {}
        for link_no in flexible_links:
            link = params.links[link_no - 1]
            beam = cast(FlexibleLink, link.flexible)
            where = f"links[{link_no - 1}]"
            beam_mass = beam.linear_density * link.length
            if abs(link.mass - beam_mass) > _MASS_TOLERANCE * beam_mass:
                raise ParameterError(
                    f"{where}.mass = {link.mass} kg must equal flexible.linear_density * length "
                    f"= {beam_mass:.6g} kg within {_MASS_TOLERANCE:.0%} (the beam's distributed "
                    "mass defines the link inertia)")
            bc = overrides.get(link_no, boundary_for_joint(link_no in self.passive_joints))
            self.modes[link_no] = BeamModes.from_link(beam, link.length, bc, normalization,
                                                      quadrature_points)
        self.boundary: dict[int, Boundary] = {i: b.boundary for i, b in self.modes.items()}

        # Coordinate layout: joints first, then the modes of each flexible link from the base.
        self.mode_slices: dict[int, slice] = {}
        start = self.n
        for link_no in flexible_links:
            count = self.modes[link_no].count
            self.mode_slices[link_no] = slice(start, start + count)
            start += count
        self.n_coordinates = start
        self.n_flexible = start - self.n
        self.active_index = np.array([j - 1 for j in self.active_joints], dtype=int)
        self.passive_index = np.array([j - 1 for j in self.passive_joints], dtype=int)
        self.flexible_index = np.arange(self.n, self.n_coordinates)
        self.modal_damping: tuple[float, ...] = _damping_ratios(modal_damping, self.n_flexible)
        self.coordinate_names: tuple[str, ...] = tuple(
            [f"q{j}" for j in range(1, self.n + 1)]
            + [f"delta{i}_{k + 1}" for i in flexible_links for k in range(self.modes[i].count)])
        self._build_coefficients()
        self._build_gravity()

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_preset(cls, name: str, *, normalization: Normalization = "tip",
                    joint_reference: JointReference = "tip",
                    modal_damping: float | Sequence[float] = 0.0) -> FlexibleArmModel:
        return cls(load_preset(name), normalization=normalization,
                   joint_reference=joint_reference, modal_damping=modal_damping)

    @classmethod
    def from_yaml(cls, path: str | Path, *, normalization: Normalization = "tip",
                  joint_reference: JointReference = "tip",
                  modal_damping: float | Sequence[float] = 0.0) -> FlexibleArmModel:
        return cls(ArmParameters.from_yaml(path), normalization=normalization,
                   joint_reference=joint_reference, modal_damping=modal_damping)

    @classmethod
    def from_source(cls, source: str, *, normalization: Normalization = "tip",
                    joint_reference: JointReference = "tip",
                    modal_damping: float | Sequence[float] = 0.0) -> FlexibleArmModel:
        """A preset name or a YAML path."""
        return cls(load_model_source(source), normalization=normalization,
                   joint_reference=joint_reference, modal_damping=modal_damping)

    def with_passive(self, joints: Iterable[int]) -> FlexibleArmModel:
        """The same arm with other passive joints; boundary conditions re-derived from them
        (Chen 2007 section 4.2), so any ``boundary_conditions`` override is dropped; the modal
        damping ratios are kept (the new modes are the same count, in the same order)."""
        params = self.params.with_changes(passive_joints=tuple(joints))
        return FlexibleArmModel(params, normalization=self.normalization,
                                joint_reference=self.joint_reference,
                                quadrature_points=self._quadrature_points,
                                modal_damping=self.modal_damping)

    def with_modal_damping(self, modal_damping: float | Sequence[float]) -> FlexibleArmModel:
        """The same model with other modal damping ratios (zeta per mode, or one for all)."""
        return FlexibleArmModel(self.params, normalization=self.normalization,
                                joint_reference=self.joint_reference,
                                boundary_conditions=self._overrides,
                                quadrature_points=self._quadrature_points,
                                modal_damping=modal_damping)

    def __repr__(self) -> str:
        bcs = ", ".join(f"link {i}: {b}" for i, b in self.boundary.items())
        return (f"FlexibleArmModel({self.params.name!r}, n={self.n}, "
                f"passive={list(self.passive_joints)}, modes={self.n_flexible}, {bcs})")

    # -- kinematic coefficients (configuration independent) --------------------------------
    def _build_coefficients(self) -> None:
        """Precompute D(q) = sum_ab cos(theta_a - theta_b) coef[a, b] (Chen 2007 eq. (1)).

        Per link i, with rows over the N + l generalized velocities:
        w_i: d theta_i / d dq; t_i: the joint-to-joint vector rate, do_{i+1} = do_i + n_i t_i dq;
        R_i = [w_i; E_i1; ..] maps dq to the coefficients of n_i P_1..(x) in v(x); G_i the Gram
        of the basis. Then v(x) = do_i + n_i (P(x)[1:] . R_i dq) and, since |n| = 1 and
        n_a . n_b = cos(theta_a - theta_b), int rho |v|^2 dx expands into three kinds of terms:
        G00 |do_i|^2, 2 (G0: R_i dq)(n_i . do_i), and dq^T R_i^T G:: R_i dq.
        """
        n, nq = self.n, self.n_coordinates
        rows_w = np.zeros((n, nq))
        rows_t = np.zeros((n, nq))
        grams: list[Array] = []
        rows_r: list[Array] = []
        slope = np.zeros(nq)          # sum of upstream tip slopes in theta (tip convention)
        for i, link in enumerate(self.params.links):
            rows_w[i, : i + 1] = 1.0
            rows_w[i] += slope
            link_no = i + 1
            if link_no in self.modes:
                modes = self.modes[link_no]
                sl = self.mode_slices[link_no]
                unit = np.zeros((modes.count, nq))
                unit[np.arange(modes.count), np.arange(sl.start, sl.stop)] = 1.0
                tip = modes.shape(np.array(link.length))
                rows_t[i] = link.length * rows_w[i] + tip @ unit
                if self.joint_reference == "tip":
                    slope = slope + modes.shape(np.array(link.length), 1) @ unit
                grams.append(modes.gram())
                rows_r.append(np.vstack([rows_w[i], unit]))
            else:
                m, lc, inertia = link.mass, link.com, link.inertia
                grams.append(np.array([[m, m * lc], [m * lc, inertia + m * lc * lc]]))
                rows_t[i] = link.length * rows_w[i]
                rows_r.append(rows_w[i][None, :])
        coef = np.zeros((n, n, nq, nq))
        # Mass of everything beyond link a, b: coefficient of t_a (x) t_b in sum_j G00_j |do_j|^2.
        g00 = np.array([g[0, 0] for g in grams])
        beyond = np.concatenate([np.cumsum(g00[::-1])[::-1][1:], [0.0]])
        for a in range(n):
            for b in range(n):
                coef[a, b] += beyond[max(a, b)] * np.outer(rows_t[a], rows_t[b])
        for j in range(n):
            g_row = grams[j][0, 1:] @ rows_r[j]
            for i in range(j):
                coef[i, j] += np.outer(rows_t[i], g_row)
                coef[j, i] += np.outer(g_row, rows_t[i])
            coef[j, j] += rows_r[j].T @ grams[j][1:, 1:] @ rows_r[j]
        self._coef = coef
        self._rows_w = rows_w
        self._rows_t = rows_t
        self._grams = grams
        self._rows_r = rows_r

    def _build_gravity(self) -> None:
        """Coefficients of V_g = g sum_b [A_b cos theta_b^0 - (u_b . q_f) sin theta_b^0]
        (module docstring): A (N,), U (N, l) with rows u_b."""
        n = self.n
        g00 = np.array([g[0, 0] for g in self._grams])
        beyond = np.concatenate([np.cumsum(g00[::-1])[::-1][1:], [0.0]])
        first_moment = np.array([g[0, 1] for g in self._grams])
        lengths = np.array([link.length for link in self.params.links])
        self._gravity_a = first_moment + lengths * beyond
        u = self._gravity_a[:, None] * self._rows_w[:, n:]       # A_b sigma_b (tip slopes)
        for link_no, modes in self.modes.items():
            b = link_no - 1
            sl = slice(self.mode_slices[link_no].start - n, self.mode_slices[link_no].stop - n)
            tip = modes.shape(np.array(modes.length))
            u[b, sl] += self._grams[b][0, 2:] + beyond[b] * tip
        self._gravity_u = u

    def dynamics_coefficients(self) -> DynamicsCoefficients:
        """The model's dynamics as :class:`DynamicsCoefficients` (fresh arrays)."""
        def sym(m: Array) -> Array:
            return np.asarray(0.5 * (m + m.T))

        n = self.n
        pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
        coef = self._coef
        g = self.params.gravity
        return DynamicsCoefficients(
            n=n, pa=np.array([a for a, _ in pairs], dtype=np.int64),
            pb=np.array([b for _, b in pairs], dtype=np.int64),
            pair=np.array([sym(coef[a, b] + coef[b, a]) for a, b in pairs]).reshape(
                len(pairs), self.n_coordinates, self.n_coordinates),
            base=np.asarray(sum(sym(coef[a, a]) for a in range(n))),
            stiffness=np.diag(self.stiffness).copy(), damping=self._damping_full.copy(),
            torque_map=self._torque_map.copy(), gravity_a=g * self._gravity_a,
            gravity_u=g * self._gravity_u)

    # -- inputs ----------------------------------------------------------------------------
    def _rigid_angles(self, q: ArrayLike, name: str = "q") -> Array:
        array = np.asarray(q, dtype=float)
        if array.ndim == 0 or array.shape[-1] not in (self.n, self.n_coordinates):
            raise StateError(f"{name} must have shape (..., {self.n}) (joint angles) or "
                             f"(..., {self.n_coordinates}) (joint angles and modal amplitudes) "
                             f"(got {array.shape})")
        if not np.all(np.isfinite(array)):
            raise StateError(f"{name} must be finite")
        return array[..., : self.n]

    def _full(self, value: ArrayLike, name: str) -> Array:
        array = np.asarray(value, dtype=float)
        if array.ndim == 0 or array.shape[-1] != self.n_coordinates:
            raise StateError(f"{name} must have shape (..., {self.n_coordinates}) "
                             f"({self.n} joint angles + {self.n_flexible} modal amplitudes) "
                             f"(got {array.shape})")
        if not np.all(np.isfinite(array)):
            raise StateError(f"{name} must be finite")
        return array

    # -- inertia and stiffness -------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> Array:
        """D(q_r) of Chen 2007 eq. (1) at q_f = 0 (assumption 2), shape (..., N+l, N+l).

        ``q`` may be the joint angles (..., N) or the full coordinates (..., N+l); the modal
        amplitudes are ignored (assumption 2 of Chen 2007 section 4.1).
        """
        theta = np.cumsum(self._rigid_angles(q), axis=-1)   # q_f = 0: joint angles add up
        cos = np.cos(theta[..., :, None] - theta[..., None, :])
        n, nq = self.n, self.n_coordinates
        # One (B, N^2) x (N^2, nq^2) product: the batch runs through BLAS, not a loop.
        d = (cos.reshape(-1, n * n) @ self._coef.reshape(n * n, nq * nq)).reshape(
            *theta.shape[:-1], nq, nq)
        return np.asarray(0.5 * (d + np.swapaxes(d, -1, -2)))

    def partition(self, q: ArrayLike) -> Partition:
        """The nine blocks of D(q) in Chen 2007 eq. (1) (active, passive, flexible)."""
        d = self.mass_matrix(q)
        idx = {"a": self.active_index, "p": self.passive_index, "f": self.flexible_index}
        blocks = {r + c: d[..., idx[r][:, None], idx[c][None, :]] for r in "apf" for c in "apf"}
        return Partition(**blocks)

    @cached_property
    def stiffness(self) -> Array:
        """K_f (l, l) = diag(EI int phi_k''^2 dx), Chen 2007 eq. (1); in the normalization's units
        (N/m per tip metre for ``"tip"``). Read-only (computed once)."""
        blocks = [self.modes[i].stiffness() for i in self.flexible_links]
        out = np.zeros((self.n_flexible, self.n_flexible))
        start = 0
        for block in blocks:
            size = block.shape[0]
            out[start: start + size, start: start + size] = block
            start += size
        out.setflags(write=False)       # cached: shared by every caller
        return out

    def stiffness_matrix(self) -> Array:
        """The (N+l, N+l) stiffness of Chen 2007 eq. (1): zero except the K_f block."""
        return self._stiffness_full.copy()

    @cached_property
    def _stiffness_full(self) -> Array:
        out = np.zeros((self.n_coordinates, self.n_coordinates))
        out[self.n:, self.n:] = self.stiffness
        return out

    def torque_map(self) -> Array:
        """(N+l, N) map from joint torques to generalized forces, Q = torque_map @ tau.

        tau_j acts between the tip tangent of link j-1 and the root tangent of link j, so its
        virtual work is tau_j d(alpha_j) with alpha_j = q_j + (c - 1) sum_k phi_j-1,k'(l) delta
        + sum_k phi_jk'(0) delta_jk (c = 1 for ``joint_reference="tip"``, 0 for "axis").
        With the tip convention and Chen 2007's boundary rule the active columns are [I; 0]:
        the right-hand side (tau_a, 0, F_f = 0) of eq. (1) and lambda of eq. (23).
        """
        return self._torque_map.copy()

    @cached_property
    def _torque_map(self) -> Array:
        out = np.zeros((self.n_coordinates, self.n))
        out[np.arange(self.n), np.arange(self.n)] = 1.0
        for link_no, modes in self.modes.items():
            sl = self.mode_slices[link_no]
            if modes.boundary == "pinned-free":     # a clamped root has no slope by definition
                out[sl, link_no - 1] += modes.shape(np.array(0.0), 1)
            if link_no < self.n and self.joint_reference == "axis":
                out[sl, link_no] -= modes.shape(np.array(modes.length), 1)  # tip slope, next
        return out

    # -- frequencies -----------------------------------------------------------------------
    def natural_frequencies(self) -> Array:
        """(l,) natural frequencies (rad/s) of each flexible link alone under its boundary
        conditions, omega_k = (b_k l)^2 sqrt(EI / (rho l^4)) (Chen 2007 section 4.2 boundary
        conditions), in the order of q_f."""
        return np.concatenate([self.modes[i].natural_frequencies for i in self.flexible_links])

    def natural_frequencies_hz(self) -> Array:
        return self.natural_frequencies() / (2.0 * math.pi)

    def vibration_frequencies(self, q: ArrayLike, locked: Locked = "none") -> Array:
        """Elastic frequencies (rad/s, ascending, (..., l)) of the linearized arm at q_r.

        Call forms: ``vibration_frequencies(q)`` (all joints free), ``(q, locked="all")``,
        ``(q, locked="active")``; q is (..., N) or (..., N + l) (q_f ignored).

        Locking a joint holds its encoder angle alpha_j (``encoder_angles``), not the
        coordinate q_j: on a pinned-free link the encoder also reads the root slope, so
        locking its (passive) joint clamps the beam root. In the coordinates
        y = [alpha, q_f] (q_r = alpha - E q_f, E from ``torque_map``) the stiffness is still
        K_f, and the frequencies solve K_f x = omega^2 M_eff x with M_eff^-1 = the q_f block
        of the inverse of D_y = T^T D T restricted to the free encoder angles and q_f:

        * ``"all"``: every encoder angle held, M_eff = (D_y)_ff. With a clamped-free link this
          is the cantilever on a fixed clamp; with a pinned-free link it is the assumed-modes
          (Rayleigh-Ritz) approximation of the clamped beam by pinned-free shapes constrained
          to zero root slope: an upper bound on the clamped frequency that converges to it
          from above as modes are added (pinned-free shapes carry no root moment).
        * ``"active"``: active encoders held, passive joints free (Chen 2007 eq. (10)'s
          elimination of the passive accelerations, in encoder coordinates).
        * ``"none"``: all joints torque-free, M_eff^-1 = (D^-1)_ff, i.e. the eigenvalues of
          (M^-1)_ff K_f in Chen 2007 eqs. (13) and (19) (unchanged by the coordinate change).
        """
        if locked == "all":
            free = np.zeros(0, dtype=int)
        elif locked == "active":
            free = self.passive_index
        elif locked == "none":
            free = np.arange(self.n)
        else:
            raise ParameterError(f"locked must be 'all', 'active' or 'none' (got {locked!r})")
        t = self._encoder_transform
        d = self.mass_matrix(q)
        dy = np.swapaxes(t, -1, -2) @ d @ t
        keep = np.concatenate([free, self.flexible_index])
        inverse = np.linalg.inv(dy[..., keep[:, None], keep[None, :]])[..., free.size:,
                                                                       free.size:]
        # K^1/2 M^-1 K^1/2 is symmetric and similar to M^-1 K (K is diagonal and > 0).
        root = np.sqrt(np.diag(self.stiffness))
        sym = root[:, None] * inverse * root[None, :]
        return np.asarray(np.sqrt(np.linalg.eigvalsh(0.5 * (sym + np.swapaxes(sym, -1, -2)))))

    # -- encoder angles (what /joint_states publishes) -------------------------------------
    @cached_property
    def _encoder_transform(self) -> Array:
        """T with q = T [alpha, q_f]: q_r = alpha - E q_f, E = torque_map[N:]^T (N, l)."""
        t = np.eye(self.n_coordinates)
        t[: self.n, self.n:] = -self._torque_map[self.n:].T
        t.setflags(write=False)
        return t

    def encoder_matrix(self) -> Array:
        """(N, N+l) map from q to the encoder angles, alpha = encoder_matrix() @ q; it is
        ``torque_map().T`` (the encoder angle is the torque's work coordinate)."""
        return self._torque_map.T.copy()

    def encoder_angles(self, q: ArrayLike) -> Array:
        """The joint angles as an encoder at each joint reads them, (..., N).

        Call forms: ``encoder_angles(q)`` with q = [q_r, q_f] of shape (..., N+l); the same
        linear map takes rates to encoder rates (``encoder_angles(dq)``). Convention in the
        module docstring ("Encoder angles"): alpha_j is the angle from the tangent of the
        link-(j-1) side to the tangent of the link-j side of joint j; on a pinned-free link
        alpha_j = q_j + sum_k phi_jk'(0) delta_jk.
        """
        return np.asarray(self._full(q, "q") @ self._torque_map)

    def joint_coordinates(self, alpha: ArrayLike, q_f: ArrayLike) -> Array:
        """Inverse of ``encoder_angles``: q_r (..., N) from encoder angles alpha (..., N) and
        the modal amplitudes q_f (..., l) (measured, e.g. by strain gauges)."""
        a = np.asarray(alpha, dtype=float)
        f = np.asarray(q_f, dtype=float)
        if a.ndim == 0 or a.shape[-1] != self.n or not np.all(np.isfinite(a)):
            raise StateError(f"alpha must be finite with shape (..., {self.n}) (got {a.shape})")
        if f.ndim == 0 or f.shape[-1] != self.n_flexible or not np.all(np.isfinite(f)):
            raise StateError(f"q_f must be finite with shape (..., {self.n_flexible}) "
                             f"(got {f.shape})")
        return np.asarray(a - f @ self._torque_map[self.n:])

    # -- energies --------------------------------------------------------------------------
    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """T = 1/2 dq^T D(q_r) dq (Chen 2007 eq. (1) inertia), dq of shape (..., N+l)."""
        v = self._full(dq, "dq")
        return np.asarray(0.5 * np.einsum("...p,...pq,...q->...", v, self.mass_matrix(q), v))

    def elastic_energy(self, q: ArrayLike) -> Array:
        """V = 1/2 q_f^T K_f q_f (Chen 2007 eq. (1) stiffness), q of shape (..., N+l)."""
        qf = self._full(q, "q")[..., self.n:]
        return np.asarray(0.5 * np.einsum("...p,pq,...q->...", qf, self.stiffness, qf))

    def potential_energy(self, q: ArrayLike) -> Array:
        """Gravity potential V_g (..., ) of the distributed masses, first order in q_f
        (module docstring "Gravity"); q of shape (..., N+l). Zero when gravity is 0."""
        qq = self._full(q, "q")
        theta = np.cumsum(qq[..., : self.n], axis=-1)
        load = qq[..., self.n:] @ self._gravity_u.T                  # (..., N): u_b . q_f
        return np.asarray(self.params.gravity * np.sum(
            self._gravity_a * np.cos(theta) - load * np.sin(theta), axis=-1))

    def energy(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """T + V_e + V_g: kinetic, elastic and gravity energy (V_g = 0 for a horizontal arm)."""
        return self.kinetic_energy(q, dq) + self.elastic_energy(q) + self.potential_energy(q)

    def gravity_force(self, q: ArrayLike) -> Array:
        """dV_g/dq (..., N+l), the gravity term of the equations of motion (it enters as
        D ddq + b + K q + dV_g/dq = Q). theta_b^0 depends on q_1..q_b, so the joint entries
        are reverse cumulative sums over the links; the modal entries -g sum_b u_b sin."""
        qq = self._full(q, "q")
        return self._gravity_force(qq)

    def _gravity_force(self, qq: Array) -> Array:
        g = self.params.gravity
        out = np.zeros(qq.shape)
        if g == 0.0:
            return out
        theta = np.cumsum(qq[..., : self.n], axis=-1)
        sin, cos = np.sin(theta), np.cos(theta)
        load = qq[..., self.n:] @ self._gravity_u.T
        per_link = -g * (self._gravity_a * sin + load * cos)
        out[..., : self.n] = np.cumsum(per_link[..., ::-1], axis=-1)[..., ::-1]
        out[..., self.n:] = -g * (sin @ self._gravity_u)
        return out

    def gravity_hessian(self, q: ArrayLike) -> Array:
        """d^2 V_g / dq^2 (..., N+l, N+l) (the gravity stiffness of a linearization);
        the q_f q_f block is 0 (V_g is linear in q_f)."""
        qq = self._full(q, "q")
        g = self.params.gravity
        n = self.n
        theta = np.cumsum(qq[..., :n], axis=-1)
        sin, cos = np.sin(theta), np.cos(theta)
        load = qq[..., n:] @ self._gravity_u.T
        per_link = g * (-self._gravity_a * cos + load * sin)           # (..., N)
        tail = np.cumsum(per_link[..., ::-1], axis=-1)[..., ::-1]        # sum over b >= c
        index = np.maximum.outer(np.arange(n), np.arange(n))
        out = np.zeros((*qq.shape[:-1], self.n_coordinates, self.n_coordinates))
        out[..., :n, :n] = tail[..., index]
        cross = -g * cos[..., :, None] * self._gravity_u                 # (..., N, l)
        cross_tail = np.cumsum(cross[..., ::-1, :], axis=-2)[..., ::-1, :]
        out[..., :n, n:] = cross_tail
        out[..., n:, :n] = np.swapaxes(cross_tail, -1, -2)
        return out

    @cached_property
    def damping_coefficients(self) -> Array:
        """(l,) viscous coefficients c_k = 2 zeta_k omega_k m_k of the modes (module docstring
        "Modal damping"); N s/m per tip metre for the ``"tip"`` normalization. Read-only."""
        omega = self.natural_frequencies()
        mass = np.concatenate([np.diag(self.modes[i].gram())[2:] for i in self.flexible_links])
        out = 2.0 * np.asarray(self.modal_damping) * omega * mass
        out.setflags(write=False)
        return out

    def damping_force(self, dq: ArrayLike) -> Array:
        """Dissipative generalized force (..., N+l) moved to the left-hand side: joint
        friction f_j dq_j on the joints and c_k ddelta_k on the modes."""
        v = self._full(dq, "dq")
        return np.asarray(v * self._damping_full)

    @cached_property
    def _damping_full(self) -> Array:
        friction = (np.zeros(self.n) if self.params.friction is None
                    else np.asarray(self.params.friction, dtype=float))
        out = np.concatenate([friction, self.damping_coefficients])
        out.setflags(write=False)
        return out

    # -- dynamics with D = D(q_r) ----------------------------------------------------------
    def mass_matrix_derivative(self, q: ArrayLike) -> Array:
        """dD/dq_i for the N joint angles, shape (..., N, N+l, N+l) (D does not depend on q_f).

        theta_a = sum_{c <= a} q_c, so d cos(theta_a - theta_b) / dq_i =
        -sin(theta_a - theta_b) ([a >= i] - [b >= i]).
        """
        theta = np.cumsum(self._rigid_angles(q), axis=-1)
        n, nq = self.n, self.n_coordinates
        sin = np.sin(theta[..., :, None] - theta[..., None, :])
        after = np.tril(np.ones((n, n)))                  # after[a, i] = [a >= i]
        weight = -sin[..., None, :, :] * (after.T[:, :, None] - after.T[:, None, :])
        d = (weight.reshape(-1, n * n) @ self._coef.reshape(n * n, nq * nq)).reshape(
            *theta.shape[:-1], n, nq, nq)
        return np.asarray(0.5 * (d + np.swapaxes(d, -1, -2)))

    def bias(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Coriolis and centrifugal vector b(q, dq) of Chen 2007 eq. (1), (..., N+l).

        From the Lagrangian 1/2 dq^T D(q_r) dq - 1/2 q_f^T K_f q_f with D frozen at q_f = 0
        (assumption 2): b_k = sum_ij (dD_ki/dq_j - 1/2 dD_ij/dq_k) dq_i dq_j. The paper's
        vibration analysis drops it (assumption 1); it is here for simulation.
        """
        v = self._full(dq, "dq")
        dd = self.mass_matrix_derivative(q)
        first = np.einsum("...jki,...i,...j->...k", dd, v, v[..., : self.n])
        second = 0.5 * np.einsum("...kij,...i,...j->...k", dd, v, v)
        out = first.copy()
        out[..., : self.n] -= second
        return np.asarray(out)

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> Array:
        """ddq (..., N+l) from Chen 2007 eq. (1) with gravity and damping:
        D(q_r) ddq + b + K q + dV_g/dq + damping_force(dq) = torque_map @ tau.

        Call form: ``forward_dynamics(q, dq, tau)`` with q, dq (..., N+l) and ``tau`` the full
        N-vector of joint torques (0 on passive joints), batched over leading axes.
        """
        qq, v = self._full(q, "q"), self._full(dq, "dq")
        t = self.check_torque(tau)
        rhs = (t @ self._torque_map.T - self.bias(qq, v) - qq @ self._stiffness_full
               - self._gravity_force(qq) - v * self._damping_full)
        return np.asarray(np.linalg.solve(self.mass_matrix(qq), rhs[..., None])[..., 0])

    def check_torque(self, tau: ArrayLike) -> Array:
        """The full torque (..., N) as floats, or StateError (non-finite, wrong shape, or
        nonzero on a passive joint)."""
        t = np.asarray(tau, dtype=float)
        if t.ndim == 0 or t.shape[-1] != self.n or not np.all(np.isfinite(t)):
            raise StateError(f"tau must be finite with shape (..., {self.n}) (got {t.shape})")
        if self.passive_index.size and np.any(t[..., self.passive_index] != 0.0):
            raise StateError(f"tau must be 0 on passive joint(s) {list(self.passive_joints)}")
        return t

    def linearize(self, q_eq: ArrayLike, tau_eq: ArrayLike | None = None) -> tuple[Array, Array]:
        """(A, B) of dx = A dx + B dtau_a about the rest point (q_eq, dq = 0, tau_eq).

        Call forms: ``linearize(q_eq)`` (tau_eq = 0), ``linearize(q_eq, tau_eq)``; q_eq of
        shape (N+l,) (or (N,): q_f = 0), tau_eq the full N-vector. x = [q, dq] (2(N+l)),
        inputs the active torques. At dq = 0 the Coriolis terms are quadratic in dq and
        drop out; with f = D^-1 (Q - K q - dV_g/dq) the exact Jacobian is
        d f/dq_i = D^-1 (-dD/dq_i f - (K + H_g)_:,i), which at a true equilibrium (f = 0) is
        -D^-1 (K + H_g) (H_g = ``gravity_hessian``); d f / d dq = -D^-1 diag(damping).
        With gravity 0, (A, B) restricted to [q_a, q_f] after eliminating the passive
        acceleration is Chen 2007 eqs. (11)-(13).
        """
        q0 = np.asarray(q_eq, dtype=float)
        if q0.shape == (self.n,):
            q0 = np.concatenate([q0, np.zeros(self.n_flexible)])
        q0 = self._full(q0, "q_eq")
        if q0.ndim != 1:
            raise StateError("linearize takes one point: q_eq of shape (N,) or (N+l,)")
        t = np.zeros(self.n) if tau_eq is None else self.check_torque(tau_eq)
        nq = self.n_coordinates
        d = self.mass_matrix(q0)
        dinv = np.linalg.inv(d)
        stiffness = self._stiffness_full + self.gravity_hessian(q0)
        accel = dinv @ (t @ self._torque_map.T - q0 @ self._stiffness_full
                        - self._gravity_force(q0))
        dd = self.mass_matrix_derivative(q0)                      # (N, nq, nq)
        jac = -dinv @ stiffness
        jac[:, : self.n] -= dinv @ np.einsum("ipq,q->pi", dd, accel)
        a = np.zeros((2 * nq, 2 * nq))
        a[:nq, nq:] = np.eye(nq)
        a[nq:, :nq] = jac
        a[nq:, nq:] = -dinv * self._damping_full[None, :]
        b = np.zeros((2 * nq, len(self.active_joints)))
        b[nq:] = dinv @ self._torque_map[:, self.active_index]
        return a, b

    # -- kinematics ------------------------------------------------------------------------
    def _frames(self, q: Array) -> tuple[Array, Array]:
        """Root positions o_i (..., N, 2) and reference-axis angles theta_i (..., N), with the
        deflections of q (small-deflection kinematics of the module docstring)."""
        qr, qf = q[..., : self.n], q[..., self.n:]
        origin = np.zeros((*q.shape[:-1], 2))
        theta = np.zeros(q.shape[:-1])
        origins, thetas = [], []
        for i, link in enumerate(self.params.links):
            theta = theta + qr[..., i]
            if i > 0 and self.joint_reference == "tip" and i in self.modes:
                modes = self.modes[i]
                theta = theta + qf[..., self.mode_slices[i].start - self.n:
                                   self.mode_slices[i].stop - self.n] @ modes.shape(
                                       np.array(modes.length), 1)
            origins.append(origin)
            thetas.append(theta)
            e = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
            n_vec = np.stack([-np.cos(theta), -np.sin(theta)], axis=-1)
            tip = link.length * e
            if i + 1 in self.modes:
                sl = self.mode_slices[i + 1]
                w = qf[..., sl.start - self.n: sl.stop - self.n] @ self.modes[i + 1].shape(
                    np.array(link.length))
                tip = tip + w[..., None] * n_vec
            origin = origin + tip
        return np.stack(origins, axis=-2), np.stack(thetas, axis=-1)

    def point_position(self, q: ArrayLike, link: int, x: ArrayLike) -> Array:
        """Position (..., len(x), 2) of the points at distance x along link ``link`` (1-based),
        deflected by q_f; x = 0 is the link's joint. Base at the origin."""
        full = self._full(q, "q")
        if isinstance(link, bool) or not isinstance(link, int) or not 1 <= link <= self.n:
            raise ParameterError(f"link must be an integer in [1, {self.n}] (got {link!r})")
        length = self.params.links[link - 1].length
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        if not np.all(np.isfinite(xs)) or np.any(xs < 0) or np.any(xs > length):
            raise StateError(f"x must lie in [0, {length}] m (the length of link {link})")
        origins, thetas = self._frames(full)
        o, th = origins[..., link - 1, :], thetas[..., link - 1]
        e = np.stack([-np.sin(th), np.cos(th)], axis=-1)
        n_vec = np.stack([-np.cos(th), -np.sin(th)], axis=-1)
        w = np.zeros((*full.shape[:-1], len(xs)))
        if link in self.modes:
            sl = self.mode_slices[link]
            w = full[..., sl][..., None, :] @ self.modes[link].shape(xs).T
            w = w[..., 0, :]
        return np.asarray(o[..., None, :] + xs[:, None] * e[..., None, :]
                          + w[..., :, None] * n_vec[..., None, :])

    def rigid_equivalent(self) -> ArmParameters:
        """The rigid arm with every flexible link replaced by its undeformed uniform beam
        (m = rho l, lc = l / 2, J = m l^2 / 12): its ArmModel mass matrix is D_rr."""
        links = []
        for link in self.params.links:
            if link.flexible is None:
                links.append(link)
                continue
            m = link.flexible.linear_density * link.length
            links.append(Link(m, link.length, 0.5 * link.length, m * link.length**2 / 12.0))
        return self.params.with_changes(links=tuple(links), name=f"{self.params.name}_rigid")


def _damping_ratios(value: float | Sequence[float], count: int) -> tuple[float, ...]:
    """zeta per mode (one value broadcast to all), each finite and >= 0, or ParameterError
    naming ``modal_damping[i]``."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        values: list[object] = [value] * count
    elif isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise ParameterError(f"modal_damping must be a number or a list of {count} numbers "
                             f"(one damping ratio per mode, >= 0; got {value!r})")
    else:
        values = list(value)
        if len(values) != count:
            raise ParameterError(f"modal_damping must have {count} entries, one damping ratio "
                                 f"per mode in q_f order (got {len(values)})")
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                or v < 0:
            raise ParameterError(f"modal_damping[{i}] must be a finite damping ratio >= 0 "
                                 f"(got {v!r})")
        out.append(float(v))
    return tuple(out)


# -- Chen 2007 section 5: every link flexible -------------------------------------------------
def all_flexible(params: ArmParameters,
                 beams: FlexibleLink | Sequence[FlexibleLink | None] | None = None,
                 *, modes: int = 1) -> ArmParameters:
    """Chen 2007 section 5, eq. (23): the same arm with every link an assumed-modes beam.

    ``beams`` gives the beam data (one FlexibleLink for all links, or one per link, None =
    keep/derive). A link without given data keeps its own ``flexible`` data; a rigid link
    without any takes E and I of the first flexible link of ``params`` and the linear density
    m / l of its own mass -- an assumption (the paper's section 5 is symbolic) that keeps the
    link masses. Every link becomes a uniform beam: mass = rho l, com = l / 2,
    inertia = m l^2 / 12, with ``modes`` modes (1 in the paper).
    """
    n = params.n
    if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= 10:
        raise ParameterError(f"modes must be an integer in [1, 10] (got {modes!r})")
    if beams is None or isinstance(beams, FlexibleLink):
        given: list[FlexibleLink | None] = [beams] * n
    else:
        given = list(beams)
        if len(given) != n:
            raise ParameterError(f"beams must have {n} entries, one per link (got {len(given)})")
    template = next((k.flexible for k in params.links if k.flexible is not None), None)
    links = []
    for i, link in enumerate(params.links):
        beam = given[i] if given[i] is not None else link.flexible
        if beam is None:
            if template is None:
                raise ParameterError(
                    f"links[{i}] has no beam data and no link of {params.name!r} is flexible: "
                    "pass beams= (a FlexibleLink, or one per link)")
            beam = replace(template, linear_density=link.mass / link.length,
                           width=None, thickness=None)
        beam = replace(beam, modes=modes)
        m = beam.linear_density * link.length
        links.append(Link(m, link.length, 0.5 * link.length, m * link.length**2 / 12.0, beam))
    return params.with_changes(links=tuple(links), name=f"{params.name}_all_flexible")


def uniform_flexible_arm(n: int, *, length: float, linear_density: float,
                         youngs_modulus: float, area_moment: float,
                         passive_joints: Sequence[int], modes: int = 1,
                         gravity: float = 0.0) -> ArmParameters:
    """An N-link arm of identical uniform beams (Chen 2007 section 5 test case)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ParameterError(f"n must be an integer >= 2 (got {n!r})")
    beam = FlexibleLink.from_mapping({"youngs_modulus": youngs_modulus, "area_moment": area_moment,
                                      "linear_density": linear_density, "modes": modes},
                                     "beam")
    m = beam.linear_density * length
    link = Link(m, length, 0.5 * length, m * length**2 / 12.0, beam)
    link.validate("links[*]")
    return ArmParameters(links=(link,) * n, passive_joints=tuple(passive_joints),
                         gravity=gravity, name=f"uniform_flexible_{n}")
