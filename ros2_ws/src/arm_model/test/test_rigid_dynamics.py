"""Rigid dynamics against an independent symbolic Lagrangian and the paper's closed form."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
import sympy as sp
from arm_model import ArmModel, closed_form

RNG = np.random.default_rng(20110101)


@cache
def symbolic_lagrangian(preset: str) -> dict[str, Any]:
    """M, C, G of a 3-link chain derived here from link kinematics (not from rigid.py)."""
    p = ArmModel.from_preset(preset).params
    q = sp.symbols("q1:4")
    dq = sp.symbols("dq1:4")
    g = sp.nsimplify(p.gravity)
    kinetic = sp.Integer(0)
    potential = sp.Integer(0)
    base_x = sp.Integer(0)
    base_y = sp.Integer(0)
    phi = sp.Integer(0)
    for i, link in enumerate(p.links):
        phi = phi + q[i]
        m, length, lc, inertia = (sp.nsimplify(v) for v in
                                  (link.mass, link.length, link.com, link.inertia))
        # angle from the upward vertical: x = sin, y = cos
        cx = base_x + lc * sp.sin(phi)
        cy = base_y + lc * sp.cos(phi)
        vx = sum(sp.diff(cx, q[j]) * dq[j] for j in range(3))
        vy = sum(sp.diff(cy, q[j]) * dq[j] for j in range(3))
        omega = sum(dq[: i + 1])
        kinetic += m * (vx**2 + vy**2) / 2 + inertia * omega**2 / 2
        potential += m * g * cy
        base_x = base_x + length * sp.sin(phi)
        base_y = base_y + length * sp.cos(phi)
    mass = sp.Matrix(3, 3, lambda r, c: sp.diff(kinetic, dq[r], dq[c]))
    grav = sp.Matrix([sp.diff(potential, qi) for qi in q])
    # Coriolis/centrifugal: d/dt(dT/ddq) - dT/dq with ddq terms removed.
    cor = sp.Matrix([sum(sp.diff(mass[r, c], q[k]) * dq[k] * dq[c]
                         for c in range(3) for k in range(3)) - sp.diff(kinetic, q[r])
                     for r in range(3)])
    return {"q": q, "dq": dq, "M": mass, "C": cor, "G": grav,
            "E": kinetic + potential,
            "f_M": sp.lambdify([q], mass, "numpy"), "f_C": sp.lambdify([q, dq], cor, "numpy"),
            "f_G": sp.lambdify([q], grav, "numpy")}


@pytest.mark.parametrize("preset", ["lai2011_table1", "lai2011_table2"])
def test_general_algorithm_matches_symbolic_lagrangian(preset: str) -> None:
    model = ArmModel.from_preset(preset)
    sym = symbolic_lagrangian(preset)
    q = RNG.uniform(-np.pi, np.pi, (20, 3))
    dq = RNG.uniform(-6, 6, (20, 3))
    for qi, dqi in zip(q, dq, strict=True):
        np.testing.assert_allclose(model.mass_matrix(qi), sym["f_M"](qi), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.coriolis(qi, dqi), np.ravel(sym["f_C"](qi, dqi)),
                                   rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(model.gravity(qi), np.ravel(sym["f_G"](qi)),
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("preset", ["lai2011_table1", "lai2011_table2"])
def test_closed_form_equals_general_form(preset: str) -> None:
    model = ArmModel.from_preset(preset)
    k = closed_form.LaiCoefficients.from_parameters(model.params)
    q = RNG.uniform(-2 * np.pi, 2 * np.pi, (500, 3))
    dq = RNG.uniform(-10, 10, (500, 3))
    scale_m = np.abs(model.mass_matrix(q)).max()
    assert np.abs(closed_form.mass_matrix(k, q) - model.mass_matrix(q)).max() < 1e-12 * scale_m
    c = model.coriolis(q, dq)
    assert np.abs(closed_form.coriolis(k, q, dq) - c).max() < 1e-12 * np.abs(c).max()
    g = model.gravity(q)
    assert np.abs(closed_form.gravity(k, q) - g).max() < 1e-12 * np.abs(g).max()
    np.testing.assert_allclose(closed_form.potential_energy(k, q), model.potential_energy(q),
                               atol=1e-12 * k.upright_energy)
    assert k.upright_energy == pytest.approx(model.upright_energy, rel=1e-15)


def test_printed_m23_is_a_misprint() -> None:
    """The printed M23 = theta4 + 2 theta6 cos q3 disagrees with the kinetic energy."""
    model = ArmModel.from_preset("lai2011_table1")
    k = closed_form.LaiCoefficients.from_parameters(model.params)
    q = np.array([0.3, -0.7, 1.1])
    printed = k.theta[3] + 2 * k.theta[5] * np.cos(q[2])
    lagrangian = float(symbolic_lagrangian("lai2011_table1")["f_M"](q)[1, 2])
    assert abs(model.mass_matrix(q)[1, 2] - lagrangian) < 1e-12
    # The misprint adds theta6 cos q3 (here 0.074 against M23 = 0.268).
    assert abs(printed - lagrangian) == pytest.approx(k.theta[5] * abs(np.cos(q[2])), rel=1e-9)
    assert abs(printed - lagrangian) > 0.2 * lagrangian


def test_mass_matrix_symmetric_positive_definite() -> None:
    for preset in ("lai2011_table1", "lai2011_table2", "chen2007_table1"):
        model = ArmModel.from_preset(preset)
        m = model.mass_matrix(RNG.uniform(-10, 10, (2000, 3)))
        np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
        assert np.linalg.eigvalsh(m).min() > 0


def test_batch_matches_single_states() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    q = RNG.uniform(-4, 4, (7, 3))
    dq = RNG.uniform(-4, 4, (7, 3))
    tau = np.zeros((7, 3))
    tau[:, [0, 2]] = RNG.uniform(-20, 20, (7, 2))
    batch = model.forward_dynamics(q, dq, tau)
    single = np.array([model.forward_dynamics(a, b, c) for a, b, c in zip(q, dq, tau, strict=True)])
    np.testing.assert_allclose(batch, single, rtol=1e-14, atol=1e-12)
    assert model.energy(q.reshape(7, 1, 3), dq.reshape(7, 1, 3)).shape == (7, 1)


def test_inverse_dynamics_inverts_forward_dynamics() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    q = RNG.uniform(-4, 4, (50, 3))
    dq = RNG.uniform(-4, 4, (50, 3))
    tau = model.full_torque(RNG.uniform(-30, 30, (50, 2)))
    ddq = model.forward_dynamics(q, dq, tau)
    np.testing.assert_allclose(model.inverse_dynamics(q, dq, ddq), tau, atol=1e-10)


def test_control_affine_form_reassembles_dynamics() -> None:
    """Lai 2011 eq. (6): ddq = F + [A B] [tau1 tau3]."""
    model = ArmModel.from_preset("lai2011_table1")
    q = RNG.uniform(-4, 4, (30, 3))
    dq = RNG.uniform(-4, 4, (30, 3))
    tau_a = RNG.uniform(-30, 30, (30, 2))
    drift, gin = model.control_affine(q, dq)
    np.testing.assert_allclose(drift + np.einsum("bij,bj->bi", gin, tau_a),
                               model.forward_dynamics(q, dq, model.full_torque(tau_a)),
                               rtol=1e-12, atol=1e-10)
    # B3 > 0 everywhere (Lai 2011 section 3.1, used to divide in law (13)).
    assert gin[:, 2, 1].min() > 0


def test_upright_energy_is_sum_of_betas() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    m = [1.285, 5.686, 2.162]
    length = [0.34, 0.29, 0.52]
    lc = [0.17, 0.145, 0.26]
    betas = [(m[0] * lc[0] + (m[1] + m[2]) * length[0]) * 9.8,
             (m[1] * lc[1] + m[2] * length[1]) * 9.8, m[2] * lc[2] * 9.8]
    assert model.upright_energy == pytest.approx(sum(betas), rel=1e-14)
    assert model.energy(np.zeros(3), np.zeros(3)) == pytest.approx(sum(betas), rel=1e-14)
    assert model.energy(np.array([np.pi, 0, 0]), np.zeros(3)) == pytest.approx(-sum(betas))
