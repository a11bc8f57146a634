"""Linearization: against a high-precision symbolic reference and the matrices Lai 2011 prints."""

from __future__ import annotations

import control
import numpy as np
import pytest
import sympy as sp
from arm_model import ArmModel, EquilibriumError

# Lai 2011 section 5 (printed with 4 decimals; Table 1, g = 9.8).
PRINTED_A_LOWER = np.array([
    [31.9336, -93.7117, 9.3598],
    [-36.9998, 293.3170, -47.1108],
    [6.2541, -246.4083, 88.4251],
])
PRINTED_B_LOWER = np.array([
    [4.4484, 8.9453],
    [-11.6945, -32.4850],
    [8.9453, 39.5914],
])
PRINTED_F = np.array([
    [-5.928, 36.918, 13.816, 0.772, 4.242, 2.771],
    [130.093, 105.894, 27.718, 35.949, 21.376, 7.702],
])


def printed_ab() -> tuple[np.ndarray, np.ndarray]:
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3:, :3] = PRINTED_A_LOWER
    b = np.zeros((6, 2))
    b[3:] = PRINTED_B_LOWER
    return a, b


def symbolic_reference(model: ArmModel, q_eq: np.ndarray, digits: int = 40) -> np.ndarray:
    """d(ddq)/d(q, dq) at (q_eq, 0) from the symbolic M, C, G of the chain, in 40 digits."""
    q = sp.symbols("q1:4")
    dq = sp.symbols("dq1:4")
    p = model.params
    kinetic = sp.Integer(0)
    potential = sp.Integer(0)
    bx = by = phi = sp.Integer(0)
    for i, link in enumerate(p.links):
        phi = phi + q[i]
        m, length, lc, inertia = (sp.Rational(str(v)) for v in
                                  (link.mass, link.length, link.com, link.inertia))
        cx, cy = bx + lc * sp.sin(phi), by + lc * sp.cos(phi)
        vx = sum(sp.diff(cx, q[j]) * dq[j] for j in range(3))
        vy = sum(sp.diff(cy, q[j]) * dq[j] for j in range(3))
        kinetic += m * (vx**2 + vy**2) / 2 + inertia * sum(dq[: i + 1]) ** 2 / 2
        potential += m * sp.Rational(str(p.gravity)) * cy
        bx, by = bx + length * sp.sin(phi), by + length * sp.cos(phi)
    mass = sp.Matrix(3, 3, lambda r, c: sp.diff(kinetic, dq[r], dq[c]))
    grav = sp.Matrix([sp.diff(potential, qi) for qi in q])
    subs = {qi: sp.Float(float(v), digits) for qi, v in zip(q, q_eq, strict=True)}
    subs.update({d: 0 for d in dq})
    m_inv = mass.subs(subs).evalf(digits).inv()
    # At rest the Coriolis terms are quadratic in dq, so only -M^-1 dG/dq survives.
    dgdq = grav.jacobian(q).subs(subs).evalf(digits)
    jac = np.zeros((3, 6))
    jac[:, :3] = np.array((-m_inv * dgdq).tolist(), dtype=float)
    return jac


@pytest.mark.parametrize("q_eq", [np.zeros(3), np.array([np.pi, 0.0, 0.0]),
                                  np.array([0.0, np.pi, np.pi])])
def test_linearization_matches_high_precision_reference(q_eq: np.ndarray) -> None:
    model = ArmModel.from_preset("lai2011_table1")
    a, b = model.linearize(q_eq)
    reference = symbolic_reference(model, q_eq)
    error = np.abs(a[3:] - reference).max()
    assert error < 1e-9, error
    np.testing.assert_allclose(b[3:], np.linalg.inv(model.mass_matrix(q_eq))[:, [0, 2]],
                               rtol=1e-14)


def test_upright_linearization_matches_printed_matrices() -> None:
    """Relative Frobenius error against Lai 2011's printed A and B (measured: 0.29 % and 0.27 %)."""
    model = ArmModel.from_preset("lai2011_table1")
    a, b = model.linearize()
    pa, pb = printed_ab()
    err_a = np.linalg.norm(a - pa) / np.linalg.norm(pa)
    err_b = np.linalg.norm(b - pb) / np.linalg.norm(pb)
    print(f"relative Frobenius error: A {err_a:.4%}, B {err_b:.4%}")
    assert err_a < 0.015
    assert err_b < 0.015


def test_lqr_gain_is_minus_printed_f() -> None:
    """Lai 2011 eq. (24): K = R^-1 B^T P (Q = I6, R = I2) equals -F as printed.

    Measured: 0.29 % relative Frobenius error; bound 2 %.
    """
    model = ArmModel.from_preset("lai2011_table1")
    a, b = model.linearize()
    k, _, poles = control.lqr(a, b, np.eye(6), np.eye(2))
    error = np.linalg.norm(k + PRINTED_F) / np.linalg.norm(PRINTED_F)
    print(f"relative error |K + F| / |F| = {error:.4%}")
    assert error < 0.02
    assert np.all(np.real(poles) < 0)
    # The printed sign (u = -F x with F as printed) is destabilizing.
    assert np.max(np.linalg.eigvals(a - b @ PRINTED_F).real) > 0


def test_upright_is_unstable_and_hanging_is_stable_oscillation() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    up, _ = model.linearize()
    assert np.linalg.eigvals(up).real.max() > 1.0
    down, _ = model.linearize(np.array([np.pi, 0.0, 0.0]))
    assert np.abs(np.linalg.eigvals(down).real).max() < 1e-6


def test_holding_torque_and_equilibrium_errors() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    np.testing.assert_allclose(model.holding_torque(np.zeros(3)), 0.0, atol=1e-12)
    # Link 1 horizontal with links 2 and 3 vertical relative to the world: joint 2 unloaded.
    q = np.array([np.pi / 2, -np.pi / 2, 0.0])
    tau = model.holding_torque(q)
    assert tau[1] == 0.0
    assert tau[0] == pytest.approx(model.gravity(q)[0])
    with pytest.raises(EquilibriumError, match="passive joint"):
        model.holding_torque(np.array([0.3, 0.0, 0.0]))
    horizontal = ArmModel(model.params.with_changes(gravity=0.0))
    np.testing.assert_array_equal(horizontal.holding_torque(np.array([0.3, 1.0, 2.0])), 0.0)
    a, _ = horizontal.linearize(np.array([0.3, 1.0, 2.0]))
    np.testing.assert_allclose(a[3:, :3], 0.0, atol=1e-12)
