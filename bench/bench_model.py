"""arm_model speed against MuJoCo stepping the same chain, measured in one run.

    .venv/bin/pip install -c constraints.txt mujoco     # benchmark-only extra (make bench does it)
    .venv/bin/python bench/bench_model.py [--batch 10000] [--steps 200]

Prints microseconds per call and ratios (ours / MuJoCo; < 1 means faster), plus a physics
cross-check: both integrate the same Lai 2011 Table 1 chain with RK4 at 1 ms for 1 s.
Targets (issue 2): one RK4 step within 3x of MuJoCo's Python-loop mj_step; batch RK4
throughput at least 10x mujoco.rollout on 2 threads.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from arm_model import ArmModel, rigid, rk4_step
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
    rows.append(("one RK4 step, fast3.Chain3.rk4_step (floats)",
                 per_call_us(lambda: chain.rk4_step(xt, (1.0, 0.0, -0.5), dt)), t_mj_step))
    print(f"\nMuJoCo {mujoco.__version__}: mj_forward {t_mj_forward:.2f} us, "
          f"mj_step (RK4) {t_mj_step:.2f} us per Python call")
    print(f"{'case':62s} {'us/call':>9s} {'ratio':>7s}")
    for name, ours_us, base in rows:
        print(f"{name:62s} {ours_us:9.2f} {ours_us / base:7.2f}")

    # Batch throughput.
    rng = np.random.default_rng(0)
    batch = rng.uniform(-np.pi, np.pi, (args.batch, 6))
    batch[:, 3:] = 0.0
    tau_b = np.zeros((args.batch, 3))
    start = time.perf_counter()
    xb: np.ndarray = batch
    for _ in range(args.steps):
        xb = rk4_step(model, xb, tau_b, dt)
    ours_rate = args.batch * args.steps / (time.perf_counter() - start)

    nstate = mujoco.mj_stateSize(mj_model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    initial = np.zeros((args.batch, nstate))
    for i in range(args.batch):
        mj_data.qpos[:] = batch[i, :3]
        mj_data.qvel[:] = 0.0
        mujoco.mj_getState(mj_model, mj_data, initial[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    datas = [mujoco.MjData(mj_model) for _ in range(2)]
    control = np.zeros((args.batch, args.steps, mj_model.nu))
    mujoco.rollout.rollout(mj_model, datas, initial[:10], control[:10])   # warm-up
    start = time.perf_counter()
    mujoco.rollout.rollout(mj_model, datas, initial, control)
    mj_rate = args.batch * args.steps / (time.perf_counter() - start)
    print(f"\nbatch B={args.batch}, {args.steps} steps: arm_model rk4_step "
          f"{ours_rate / 1e6:.2f} M steps/s; mujoco.rollout (2 threads) {mj_rate / 1e6:.2f} M "
          f"steps/s; ratio ours/mujoco {ours_rate / mj_rate:.2f} (target >= 10)")


if __name__ == "__main__":
    main()
