"""arm_model speed against MuJoCo stepping the same chain, measured in one run.

    .venv/bin/pip install -c constraints.txt mujoco     # benchmark-only extra (make bench does it)
    .venv/bin/python bench/bench_model.py [--batch 10000] [--steps 200]

Prints microseconds per call and ratios (ours / MuJoCo; < 1 means faster), plus a physics
cross-check: both integrate the same Lai 2011 Table 1 chain with RK4 at 1 ms for 1 s.
Targets (issue 2): one RK4 step within 3x of MuJoCo's Python-loop mj_step; batch RK4
throughput at least 10x mujoco.rollout on 2 threads (issue 11: the compiled ``prange``
kernel ``fast3.rollout`` on 2 numba threads, same chain, same run, same B and steps, both
recording every state, best of 3 runs each; its final states agree with MuJoCo's to
<= 1e-9).
Issue 11 item 4: relative energy drift of the passive arm (no torque, no friction) over 100 s
at 1 kHz for each integrator path (target < 1e-7).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from arm_model import ArmModel, fast3, rigid, rk4_step
from arm_model.fast3 import Chain3


def per_call_us(fn: Callable[[], object], seconds: float = 0.5) -> float:
    """Best of 5 repetitions of a timed loop, in microseconds per call."""
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        if time.perf_counter() - start > seconds / 5:
            break
        calls *= 2
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def mjcf(model: ArmModel, dt: float) -> str:
    """The chain as MJCF: hinges about +y, links along +z, so angles match Lai 2011's."""
    p = model.params
    bodies = ""
    closing = ""
    offset = 0.0
    for i, link in enumerate(p.links):
        actuated = (i + 1) in model.active_joints
        bodies += (f'<body name="link{i + 1}" pos="0 0 {offset}">'
                   f'<joint name="joint{i + 1}" type="hinge" axis="0 1 0" damping="0"/>'
                   f'<inertial pos="0 0 {link.com}" mass="{link.mass}" '
                   f'diaginertia="{link.inertia} {link.inertia} {link.inertia}"/>')
        closing += "</body>"
        offset = link.length
        del actuated
    motors = "".join(f'<motor joint="joint{j}" gear="1"/>' for j in model.active_joints)
    return (f'<mujoco><option timestep="{dt}" integrator="RK4" gravity="0 0 {-p.gravity}">'
            '<flag contact="disable" constraint="disable"/></option>'
            f"<worldbody>{bodies}{closing}</worldbody><actuator>{motors}</actuator></mujoco>")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--quick", action="store_true",
                        help="energy drift of the two per-step numpy paths over 10 s only")
    args = parser.parse_args()
    import mujoco
    import mujoco.rollout

    dt = 1e-3
    model = ArmModel.from_preset("lai2011_table1")
    chain = Chain3(model)
    x0 = np.array([2.5, 0.4, -0.6, 0.3, -0.2, 0.1])
    tau = np.array([1.0, 0.0, -0.5])

    mj_model = mujoco.MjModel.from_xml_string(mjcf(model, dt))
    mj_data = mujoco.MjData(mj_model)
    mj_data.qpos[:] = x0[:3]
    mj_data.qvel[:] = x0[3:]
    mj_data.ctrl[:] = tau[[0, 2]]

    # Physics cross-check: 1 s from x0 with constant torque.
    ours = tuple(x0)
    for _ in range(1000):
        ours = chain.rk4_step(ours, (1.0, 0.0, -0.5), dt)
    for _ in range(1000):
        mujoco.mj_step(mj_model, mj_data)
    theirs = np.concatenate([mj_data.qpos, mj_data.qvel])
    gap = np.abs(np.array(ours) - theirs).max()
    print(f"cross-check after 1 s: max |x_ours - x_mujoco| = {gap:.2e}")

    q, dq = x0[:3].copy(), x0[3:].copy()
    c = model.coefficients
    rows: list[tuple[str, float, float]] = []
    t_mj_forward = per_call_us(lambda: mujoco.mj_forward(mj_model, mj_data))
    t_mj_step = per_call_us(lambda: mujoco.mj_step(mj_model, mj_data))
    rows.append(("forward dynamics, ArmModel.forward_dynamics (validated numpy)",
                 per_call_us(lambda: model.forward_dynamics(q, dq, tau)), t_mj_forward))
    xt = (2.5, 0.4, -0.6, 0.3, -0.2, 0.1)
    rows.append(("forward dynamics, rigid.accelerations (numpy, unchecked)",
                 per_call_us(lambda: rigid.accelerations(c, q, dq, tau)), t_mj_forward))
    rows.append(("forward dynamics, fast3.Chain3 (floats)",
                 per_call_us(lambda: chain.accelerations(*xt, 1.0, 0.0, -0.5)), t_mj_forward))
    rows.append(("one RK4 step, arm_model.rk4_step (numpy)",
                 per_call_us(lambda: rk4_step(model, x0, tau, dt)), t_mj_step))
    rows.append(("one RK4 step, fast3.Chain3.rk4_step (floats, compiled)" if fast3.COMPILED
                 else "one RK4 step, fast3.Chain3.rk4_step (floats, numba missing)",
                 per_call_us(lambda: chain.rk4_step(xt, (1.0, 0.0, -0.5), dt)), t_mj_step))
    print(f"\nMuJoCo {mujoco.__version__}: mj_forward {t_mj_forward:.2f} us, "
          f"mj_step (RK4) {t_mj_step:.2f} us per Python call")
    print(f"{'case':62s} {'us/call':>9s} {'ratio':>7s}")
    for name, ours_us, base in rows:
        print(f"{name:62s} {ours_us:9.2f} {ours_us / base:7.2f}")

    python_step = fast3.python_rk4(chain.coefficients)
    fallback_us = per_call_us(lambda: python_step(*xt, 1.0, 0.0, -0.5, dt))
    print(f"{'one RK4 step, fast3.python_rk4 (fallback, plain Python)':62s} "
          f"{fallback_us:9.2f} {fallback_us / t_mj_step:7.2f}")

    bench_batch(args, model, mj_model, mj_data, dt)
    bench_energy(model, dt, numpy_seconds=10.0 if args.quick else 100.0)


def bench_batch(args: argparse.Namespace, model: ArmModel, mj_model: Any, mj_data: Any,
                dt: float) -> None:
    """Batch throughput: B states x ``steps`` RK4 steps, every state recorded, against
    mujoco.rollout on 2 threads (the same initial states, zero control)."""
    import mujoco
    import mujoco.rollout

    threads = 2
    if fast3.COMPILED:
        import numba

        available = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        numba.set_num_threads(min(threads, available))
    co = fast3.Coefficients3.from_model(model)
    rng = np.random.default_rng(0)
    batch = rng.uniform(-np.pi, np.pi, (args.batch, 6))
    batch[:, 3:] = 0.0
    tau_b = np.zeros((args.batch, 3))
    fast3.rollout(co, batch[:100], tau_b[:100], dt, 2, trajectory=True)   # warm-up / load

    def best_rate(run: Callable[[], object], repeats: int = 3) -> float:
        """Steps per second of the fastest of ``repeats`` runs (load on the shared cores
        only ever slows a run down)."""
        best = math.inf
        for _ in range(repeats):
            start = time.perf_counter()
            run()
            best = min(best, time.perf_counter() - start)
        return args.batch * args.steps / best

    traj = fast3.rollout(co, batch, tau_b, dt, args.steps, trajectory=True)
    compiled_rate = best_rate(lambda: fast3.rollout(co, batch, tau_b, dt, args.steps,
                                                    trajectory=True))
    final_rate = best_rate(lambda: fast3.rollout(co, batch, tau_b, dt, args.steps))
    start = time.perf_counter()
    xb: np.ndarray = batch
    for _ in range(args.steps):
        xb = rk4_step(model, xb, tau_b, dt)
    public_rate = args.batch * args.steps / (time.perf_counter() - start)
    numpy_step = fast3.make_rk4(co, np.cos, np.sin)
    numpy_steps = max(1, args.steps // 4)
    start = time.perf_counter()
    state = tuple(batch.T)
    for _ in range(numpy_steps):
        state = numpy_step(*state, *tau_b.T, dt)
    numpy_rate = args.batch * numpy_steps / (time.perf_counter() - start)

    nstate = mujoco.mj_stateSize(mj_model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    initial = np.zeros((args.batch, nstate))
    for i in range(args.batch):
        mj_data.qpos[:] = batch[i, :3]
        mj_data.qvel[:] = 0.0
        mujoco.mj_getState(mj_model, mj_data, initial[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    datas = [mujoco.MjData(mj_model) for _ in range(threads)]
    control = np.zeros((args.batch, args.steps, mj_model.nu))
    mujoco.rollout.rollout(mj_model, datas, initial[:10], control[:10])   # warm-up
    mj_states, _ = mujoco.rollout.rollout(mj_model, datas, initial, control)
    mj_rate = best_rate(lambda: mujoco.rollout.rollout(mj_model, datas, initial, control))
    # MuJoCo's full-physics state is [time, qpos, qvel, act]: compare qpos, qvel at the end.
    gap = float(np.abs(mj_states[:, -1, 1:7] - traj[:, -1]).max())
    print(f"\nbatch B={args.batch}, {args.steps} steps, every state recorded "
          f"(mujoco.rollout on {threads} threads: {mj_rate / 1e6:.2f} M steps/s):")
    print(f"{'path':62s} {'M st/s':>9s} {'ratio':>7s}")
    for name, rate in (
            (f"fast3.rollout (compiled, prange, {threads} threads)" if fast3.COMPILED
             else "fast3.rollout (numba missing: numpy binding)", compiled_rate),
            ("fast3.rollout, final states only (no trajectory written)", final_rate),
            ("arm_model.rk4_step per step (validated; compiled for 3 links)", public_rate),
            ("fast3 numpy binding per step (the fallback without numba)", numpy_rate)):
        print(f"{name:62s} {rate / 1e6:9.2f} {rate / mj_rate:7.2f}")
    print(f"ratio fast3.rollout / mujoco.rollout: {compiled_rate / mj_rate:.1f} (target >= 10: "
          f"{'met' if compiled_rate >= 10 * mj_rate else 'NOT met'}); final states agree with "
          f"MuJoCo to {gap:.1e} (target <= 1e-9: {'met' if gap <= 1e-9 else 'NOT met'})")


def relative_drift(model: ArmModel, states: np.ndarray, e_start: float) -> float:
    """max |E(t) - E(0)| / |E(0)| over recorded states (..., 6), Lai 2011 eq. (2)."""
    energy = model.energy(states[..., :3], states[..., 3:])
    return float(np.max(np.abs(energy - e_start)) / abs(e_start))


def bench_energy(model: ArmModel, dt: float, seconds: float = 100.0,
                 numpy_seconds: float = 100.0) -> None:
    """Relative energy drift of the passive arm (no torque, no friction) over ``seconds``
    at 1 / dt for each integrator path, energy checked every 10 ms (the two per-step numpy
    paths over ``numpy_seconds``: they cost ~0.3 ms a step on one state)."""
    params = model.params.with_changes(friction=(0.0, 0.0, 0.0))
    passive = ArmModel(params)
    co = fast3.Coefficients3.from_model(passive)
    x0 = np.array([2.5, 0.4, -0.6, 0.0, 0.0, 0.0])     # test_integrators' generic start
    e_start = float(passive.energy(x0[:3], x0[3:]))
    steps = round(seconds / dt)
    every = 10
    zero3 = np.zeros((1, 3))
    print(f"\nenergy drift, passive arm, {seconds:g} s at {1 / dt:g} Hz, x0 = {x0.tolist()} "
          f"(|E(0)| = {abs(e_start):.2f} J), max |E - E(0)| / |E(0)| (target < 1e-7):")

    def scalar(step: Callable[..., tuple[float, ...]]) -> np.ndarray:
        x = tuple(x0.tolist())
        out = np.empty((steps // every, 6))
        for k in range(steps // every):
            for _ in range(every):
                x = step(*x, 0.0, 0.0, 0.0, dt)
            out[k] = x
        return out

    def arrays(step: Callable[[np.ndarray], np.ndarray], span: float = seconds) -> np.ndarray:
        x = x0[None].copy()
        count = round(span / dt) // every
        out = np.empty((count, 6))
        for k in range(count):
            for _ in range(every):
                x = step(x)
            out[k] = x[0]
        return out

    numpy_step = fast3.make_rk4(co, np.cos, np.sin)
    paths: list[tuple[str, Callable[[], np.ndarray]]] = [
        ("fast3.rollout (compiled batch kernel)" if fast3.COMPILED else
         "fast3.rollout (numpy binding)",
         lambda: fast3.rollout(co, x0[None], zero3, dt, steps,
                               trajectory=True)[0, every - 1::every]),
        ("fast3 scalar step (compiled)" if fast3.COMPILED else "fast3 scalar step (Python)",
         lambda: scalar(fast3.make_rk4(co))),
        ("fast3.python_rk4 (plain Python floats)", lambda: scalar(fast3.python_rk4(co))),
        ("arm_model.rk4_step (public API)", lambda: arrays(
            lambda x: rk4_step(passive, x, zero3, dt))),
        (f"fast3 numpy binding ({numpy_seconds:g} s)", lambda: arrays(
            lambda x: np.stack(numpy_step(*x.T, *zero3.T, dt), axis=-1), numpy_seconds)),
        (f"rigid (general N-link numpy path, {numpy_seconds:g} s)", lambda: arrays(
            lambda x: _rigid_rk4(passive, x, zero3, dt), numpy_seconds)),
    ]
    for name, run in paths:
        start = time.perf_counter()
        drift = relative_drift(passive, run(), e_start)
        wall = time.perf_counter() - start
        print(f"  {name:60s} {drift:9.2e}  ({'met' if drift < 1e-7 else 'NOT met'}; "
              f"{wall:.1f} s)")


def _rigid_rk4(model: ArmModel, x: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
    """RK4 on the general algorithm of ``rigid`` (what N != 3 chains use)."""
    def f(state: np.ndarray) -> np.ndarray:
        return np.concatenate([state[..., 3:], rigid.accelerations(
            model.coefficients, state[..., :3], state[..., 3:], tau)], axis=-1)
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


if __name__ == "__main__":
    main()
