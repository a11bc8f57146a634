"""The written-out 3-link kernel (fast3) agrees with the general dynamics."""

from __future__ import annotations

import numpy as np
from arm_model import ArmModel, fast3, rk4_step


def test_rk4_and_lai_terms_match_arm_model() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    co = fast3.Coefficients3.from_model(model)
    rng = np.random.default_rng(1)
    x = rng.normal(size=(20, 6)) * 3
    tau = rng.normal(size=(20, 3)) * 20
    tau[:, 1] = 0.0
    reference = rk4_step(model, x, tau, 1e-3)
    batch = fast3.rk4_step_batch(co, x, tau, 1e-3)
    step = fast3.make_rk4(co)
    scalar = np.array([step(*x[i], *tau[i], 1e-3) for i in range(20)])
    np.testing.assert_allclose(batch, reference, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(scalar, batch, rtol=1e-13, atol=1e-13)
    drift, gin = model.control_affine(x[:, :3], x[:, 3:])
    f3, a3, b3, energy = fast3.make_lai_terms(co, np.cos, np.sin)(*x.T)
    np.testing.assert_allclose(f3, drift[:, 2], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(a3, gin[:, 2, 0], rtol=1e-10)
    np.testing.assert_allclose(b3, gin[:, 2, 1], rtol=1e-10)
    np.testing.assert_allclose(energy, model.energy(x[:, :3], x[:, 3:]), rtol=1e-12,
                               atol=1e-10)
    assert np.all(b3 > 0)                       # Lai 2011, below eq. (12)
