"""Decay of link 3's vibration under vibration_lqr against Chen 2007's sigma_min (issue 19).

    .venv/bin/python bench/explore_vibration_decay.py [--duration 10] [--out decay.csv]
    .venv/bin/python bench/explore_vibration_decay.py --swingup      # the flexible3 preset

Not a benchmark (``make bench`` runs bench_*.py only): an exploration for the reproduction
of Chen 2007 Figs. 2 and 3 in the loop. For each (q2, q3) of a list that holds the
rank-deficient points of Fig. 2 and points near them, joint 3 passive (link 3 pinned-free)
and joint 2 passive (clamped-free): the arm is held at the configuration by vibration_lqr
(default, fixed weights) from a 5 mm tip deflection at rest, in closed loop at 1 kHz (ZOH,
RK4 substeps of the step rule, the law fed the encoder angles and the measured modal state),
and the script prints sigma_min of the vibration controllability matrix Gamma
(arm_analysis.vibration), the times at which the envelope of the elastic energy falls 10x and
100x, the energy left at the end (envelope over the last 0.5 s), the peak torque, the
passive joint's drift and the rigid LQR's energy left -- or when a loop diverges (modal
amplitude beyond 10 cm: the 1 kHz sampled loop is unstable). At the
rank-deficient points it also starts from 20 mm, to see any nonlinear coupling.

``--swingup`` instead runs Lai 2011's law (``lai2011``, latched, designed on the rigid arm, fed
the encoder angles) on ``lai2011_table1_flexible3`` from Lai's x0 within 30/40 N m, and prints
the tip deflection and elastic energy the swing-up excites (the preset's EI is chosen for it).
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from typing import Any

import numpy as np
from arm_analysis.vibration import vibration_test
from arm_controller.vibration_lqr import VibrationLQR, VibrationLQRRigid
from arm_model.flexible import FlexibleArmModel
from arm_model.flexible_step import FlexibleStepper, step_rule
from numpy.typing import NDArray

Array = NDArray[np.floating[Any]]
CONFIGURATIONS = [(0, 90), (0, 270), (180, 90), (180, 270), (0, 92), (0, 95), (0, 100),
                  (0, 110), (3, 90), (10, 90), (30, 90), (178, 270), (180, 260), (0, 0),
                  (0, 180), (60, 45), (30, 120), (90, 90), (120, 200), (45, 300)]


def run(model: FlexibleArmModel, law: VibrationLQR | VibrationLQRRigid, q: Array,
        deflection: float, duration: float, dt: float = 1e-3) -> dict[str, float]:
    stepper = FlexibleStepper(model)
    substeps = step_rule(model).substeps(dt)
    nq, n = model.n_coordinates, model.n
    x = np.zeros(2 * nq)
    x[:n] = q
    x[n] = deflection
    out = np.empty_like(x)
    tau = np.zeros(n)
    energies = [float(model.elastic_energy(x[:nq]))]
    peak = 0.0
    diverged = math.nan
    for k in range(round(duration / dt)):
        law.measure_elastic(x[n:nq], x[nq + n:])
        tau_a = law.compute(k * dt, model.encoder_angles(x[:nq]), model.encoder_angles(x[nq:]))
        peak = max(peak, float(np.max(np.abs(tau_a))))
        tau[model.active_index] = tau_a
        stepper.step_unchecked(x, tau, dt / substeps, substeps, out)
        x, out = out, x
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[n:nq])) > 0.1 * deflection / 5e-3:
            diverged = (k + 1) * dt           # unstable loop: stop (beyond the model's range)
            break
        energies.append(float(model.elastic_energy(x[:nq])))
    if not math.isnan(diverged):
        return {"t10": math.inf, "t100": math.inf, "left": math.inf, "peak_torque": peak,
                "passive_drift": math.nan, "diverged": diverged}
    e = np.array(energies)
    t = np.arange(len(e)) * dt
    envelope = np.maximum.accumulate(e[::-1])[::-1]

    def fall(factor: float) -> float:
        below = np.flatnonzero(envelope < e[0] / factor)
        return float(t[below[0]]) if below.size else math.inf

    tail = e[t >= t[-1] - 0.5]
    return {"t10": fall(10.0), "t100": fall(100.0), "left": float(tail.max() / e[0]),
            "peak_torque": peak, "passive_drift": float(x[model.passive_index[0]]
                                                        - q[model.passive_index[0]]),
            "diverged": diverged}


def swingup(duration: float = 30.0, dt: float = 1e-3) -> None:
    from arm_controller.registry import make_controller
    from arm_model import ArmModel

    model = FlexibleArmModel.from_preset("lai2011_table1_flexible3")
    law = make_controller("lai2011", ArmModel(model.params), {"policy": "latched"}, [30.0, 40.0])
    stepper = FlexibleStepper(model)
    substeps = step_rule(model).substeps(dt)
    nq, n = model.n_coordinates, model.n
    x = np.zeros(2 * nq)
    x[:n] = [math.pi, 0.0, math.pi / 8]
    out = np.empty_like(x)
    tau = np.zeros(n)
    rows = []
    for k in range(round(duration / dt)):
        tau[model.active_index] = law.compute(k * dt, model.encoder_angles(x[:nq]),
                                              model.encoder_angles(x[nq:]))
        stepper.step_unchecked(x, tau, dt / substeps, substeps, out)
        x, out = out, x
        rows.append((k * dt, x[n], float(model.elastic_energy(x[:nq])), law.status().mode))
    t = np.array([r[0] for r in rows])
    tip = np.array([r[1] for r in rows])
    energy = np.array([r[2] for r in rows])
    print(f"lai2011 (latched) on lai2011_table1_flexible3, {substeps} RK4 substeps per ms: "
          f"first clamped frequency {model.natural_frequencies_hz()[0]:.2f} Hz")
    for name in ("posture", "pumping", "balance"):
        mask = np.array([r[3] == name for r in rows])
        if mask.any():
            print(f"  {name:8s} from {t[mask][0]:6.2f} s: peak |tip deflection| "
                  f"{1e3 * np.max(np.abs(tip[mask])):7.2f} mm, peak elastic energy "
                  f"{np.max(energy[mask]):.3g} J")
    final = x[:n]
    print(f"  final mode {rows[-1][3]}, absolute angles from upright "
          f"{np.degrees(np.cumsum(final)) % 360}, tip deflection over the last 2 s: "
          f"{1e3 * np.ptp(tip[t >= t[-1] - 2.0]):.2f} mm peak to peak")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", default="")
    parser.add_argument("--swingup", action="store_true")
    args = parser.parse_args()
    if args.swingup:
        swingup()
        return
    base = FlexibleArmModel.from_preset("chen2007_table1")
    rows = []
    header = (f"{'passive':>7s} {'q2':>4s} {'q3':>4s} {'sigma_min':>10s} {'t10 s':>7s} "
              f"{'t100 s':>7s} {'left':>9s} {'peak Nm':>8s} {'drift':>7s} {'rigid left':>10s}")
    print(header)
    start = time.perf_counter()
    for passive in (3, 2):
        model = base.with_passive([passive])
        for q2, q3 in CONFIGURATIONS:
            q = np.radians([0.0, q2, q3])
            sigma = vibration_test(model, q).min_singular_value
            params = {"target": [float(v) for v in q]}
            amplitudes = [5e-3, 2e-2] if sigma < 1e-9 else [5e-3]
            for amplitude in amplitudes:
                flex = run(model, VibrationLQR(model, params), q, amplitude, args.duration)
                rigid = run(model, VibrationLQRRigid(model, params), q, amplitude,
                            args.duration)
                row = {"passive": passive, "q2": q2, "q3": q3, "sigma_min": sigma,
                       "deflection": amplitude, **flex, "rigid_left": rigid["left"],
                       "rigid_t100": rigid["t100"], "rigid_diverged": rigid["diverged"]}
                rows.append(row)
                print(f"{passive:7d} {q2:4d} {q3:4d} {sigma:10.3g} {flex['t10']:7.3f} "
                      f"{flex['t100']:7.3f} {flex['left']:9.2e} {flex['peak_torque']:8.3f} "
                      f"{flex['passive_drift']:7.4f} "
                      + (f"{rigid['left']:10.2e}" if math.isnan(rigid["diverged"]) else
                         f"diverged at {rigid['diverged']:.3f} s")
                      + ("" if amplitude == 5e-3 else f"  (from {amplitude * 1e3:.0f} mm)"),
                      flush=True)
    finite = [r for r in rows if math.isfinite(r["t100"]) and r["sigma_min"] > 1e-9
              and r["passive"] == 3]
    if len(finite) >= 3:
        slope, _ = np.polyfit(np.log([r["sigma_min"] for r in finite]),
                              np.log([r["t100"] for r in finite]), 1)
        print(f"joint 3 passive: log t100 = {slope:.2f} log sigma_min + c over {len(finite)} "
              "configurations with a finite t100")
    print(f"wall {time.perf_counter() - start:.0f} s")
    if args.out:
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
