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
    batch = fast3.rollout(co, x, tau, 1e-3, 1)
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


def test_compiled_python_and_numpy_bindings_agree() -> None:
    """One source, three bindings (numba when installed, plain floats, numpy arrays): the
    same RK4 step to rounding, and the batch rollout equals repeated single steps."""
    model = ArmModel.from_preset("lai2011_table2")
    co = fast3.Coefficients3.from_model(model)
    rng = np.random.default_rng(7)
    x = rng.normal(size=(100, 6)) * 2
    tau = rng.normal(size=(100, 3)) * 5
    tau[:, 1] = 0.0
    default = fast3.make_rk4(co)
    python = fast3.python_rk4(co)
    arrays = np.stack(fast3.make_rk4(co, np.cos, np.sin)(*x.T, *tau.T, 1e-3), axis=-1)
    for i in range(0, 100, 9):
        np.testing.assert_allclose(default(*x[i], *tau[i], 1e-3), arrays[i], rtol=1e-13,
                                   atol=1e-13)
        np.testing.assert_allclose(python(*x[i], *tau[i], 1e-3), arrays[i], rtol=1e-13,
                                   atol=1e-13)
    traj = fast3.rollout(co, x, tau, 1e-3, 5, trajectory=True)
    final = fast3.rollout(co, x, tau, 1e-3, 5)
    assert traj.shape == (100, 5, 6)
    np.testing.assert_array_equal(traj[:, -1], final)
    np.testing.assert_allclose(traj[:, 0], arrays, rtol=1e-13, atol=1e-13)
    ref: np.ndarray = x
    for _ in range(5):
        ref = rk4_step(model, ref, tau, 1e-3)
    np.testing.assert_allclose(final, ref, rtol=1e-12, atol=1e-12)


def test_fallback_without_numba_runs_the_same_equations() -> None:
    """ARM_MODEL_JIT=0 (as without numba): plain Python / numpy, same numbers."""
    import ast
    import os
    import subprocess
    import sys

    code = ("import numpy as np; from arm_model import ArmModel, fast3, rk4_step;"
            "assert not fast3.COMPILED;"
            "m = ArmModel.from_preset('lai2011_table1');"
            "x = np.array([[2.5, 0.4, -0.6, 0.3, -0.2, 0.1]] * 70);"
            "t = np.tile([1.0, 0.0, -0.5], (70, 1));"
            "print(repr(rk4_step(m, x, t, 1e-3)[0].tolist()))")
    env = {**os.environ, "ARM_MODEL_JIT": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout
    model = ArmModel.from_preset("lai2011_table1")
    here = rk4_step(model, np.array([2.5, 0.4, -0.6, 0.3, -0.2, 0.1]),
                    np.array([1.0, 0.0, -0.5]), 1e-3)
    np.testing.assert_allclose(ast.literal_eval(out), here, rtol=1e-13, atol=1e-13)
