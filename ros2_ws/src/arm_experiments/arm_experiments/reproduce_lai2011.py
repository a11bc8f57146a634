"""``armctl reproduce lai2011 --out DIR``: the paper's simulation (Lai 2011 section 5) re-run.

Runs both parameter tables from the paper's x0 = [pi, 0, pi/8, 0, 0, 0] with the printed
gains, unlimited and saturated at the claimed 30 / 40 N m, plus diagnostic runs that explain
what is not reproduced (the ``latched`` policy, which keeps pumping and, as the paper's
structure, keeps balance once entered; the same run with the opt-in safety exit that is not in
the paper; the zero-order-hold effect on law (13); and one clearly labelled sensitivity run with
eta1 = 0.58). Writes DIR/reproduction-lai2011.md, its
figures under DIR/figures/lai2011_*.png and every run's bag and summary under DIR/runs/.
Nothing in the report is typed in by hand except the paper's printed numbers: every measured
value comes from the runs of this invocation.
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.lai2011 import Lai2011Controller
from arm_controller.regions import absolute_angle_distances
from arm_controller.registry import make_controller
from arm_model import ArmModel, wrap_angle
from arm_model.plant import PlantConfig

from .bag_io import read_bag
from .bag_report import plot_bag
from .episode import EpisodeConfig, run_episode, simulate
from .sweep import SweepGrid, plot_success_map, run_sweep, sweep_summary

X0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)
NEAR_UPRIGHT = (0.08, -0.1, 0.12, 0.1, 0.0, -0.1)

# Lai 2011 section 5, as printed.
PAPER_A = np.array([
    [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1],
    [31.9336, -93.7117, 9.3598, 0, 0, 0],
    [-36.9998, 293.3170, -47.1108, 0, 0, 0],
    [6.2541, -246.4083, 88.4251, 0, 0, 0]])
PAPER_B = np.array([[0, 0, 0, 4.4484, -11.6945, 8.9453],
                    [0, 0, 0, 8.9453, -32.4850, 39.5914]]).T
PAPER_F = np.array([[-5.928, 36.918, 13.816, 0.772, 4.242, 2.771],
                    [130.093, 105.894, 27.718, 35.949, 21.376, 7.702]])
CLAIMS = {"t1": 15.85, "t2": 19.32, "done_within": 25.0, "tau1_max": 30.0, "tau3_max": 40.0}
RK4_REAL_AXIS_LIMIT = 2.785   # |lambda dt| where classical RK4 stops being stable on R^-
#: The opt-in safety exit of the latched policy (NOT in Lai 2011; the former default).
SAFETY_ANGLE = math.pi / 3
SWEEP_POINTS = 20
#: Printed by `armctl reproduce` before the run: docs/reproduction-lai2011.md's measured run.
EXPECTED_DURATION = "about 5.5 min (327 s of wall time in the run of docs/reproduction-lai2011.md)"
SWEEP_DURATION = 100.0
SETTLED = 1e-3                # "settled": wrapped max |x| below this until the end of the run
_SWEEP_MARK = "<!-- sweep section -->"
_CHANGES_MARK = "<!-- changes section -->"
#: The sweeps of section 4: name (figure lai2011_sweep_<name>.png) -> controller parameters.
SWEEPS: dict[str, dict[str, Any]] = {
    "paper": {"policy": "paper"},
    "latched": {"policy": "latched"},
    "latched_safety": {"policy": "latched", "safety_angle": SAFETY_ANGLE},
}


@dataclass(frozen=True)
class Run:
    key: str
    preset: str
    policy: str
    limits: tuple[float, float] | None
    duration: float
    extra: tuple[tuple[str, float], ...] = ()
    role: str = "paper"          # "paper" (the reproduction) or "diagnostic"
    note: str = ""
    x0: tuple[float, ...] = X0

    @property
    def label(self) -> str:
        table = "Table 1" if self.preset.endswith("table1") else "Table 2"
        limits = ("unlimited" if self.limits is None
                  else f"saturated {self.limits[0]:g}/{self.limits[1]:g}")
        extra = "".join(f", {k} = {v:.4g}" for k, v in self.extra)
        start = "" if self.x0 == X0 else f", x0 = {list(self.x0)}"
        span = "" if self.duration == 100.0 else f", {self.duration:g} s"
        return f"{table}, {self.policy}, {limits}{extra}{start}{span}"


RUNS = (
    Run("t1_paper_unlimited", "lai2011_table1", "paper", None, 100.0),
    Run("t1_paper_sat", "lai2011_table1", "paper", (30.0, 40.0), 100.0),
    Run("t2_paper_unlimited", "lai2011_table2", "paper", None, 100.0),
    Run("t2_paper_sat", "lai2011_table2", "paper", (30.0, 40.0), 100.0),
    Run("t1_latched_unlimited", "lai2011_table1", "latched", None, 100.0, role="diagnostic",
        note="hysteresis: pumping is kept once Sigma12 was entered, balance once Sigma2 was "
        "entered (the paper's structure)"),
    Run("t1_latched_sat", "lai2011_table1", "latched", (30.0, 40.0), 100.0, role="diagnostic",
        note="as above, torques saturated"),
    Run("t1_latched_sat_long", "lai2011_table1", "latched", (30.0, 40.0), 300.0,
        role="diagnostic", note="as above, run on to 300 s: when Sigma2 is met saturated"),
    Run("t1_latched_safety", "lai2011_table1", "latched", None, 100.0,
        (("safety_angle", SAFETY_ANGLE),), role="diagnostic",
        note="latched with the opt-in safety exit (NOT in the paper; this project's former "
        "default): balance is left when an absolute angle is farther than pi/3 from upright"),
    Run("t2_latched_unlimited", "lai2011_table2", "latched", None, 100.0, role="diagnostic",
        note="Table 2 pumping at 1 kHz"),
    Run("t1_latched_eta1", "lai2011_table1", "latched", None, 60.0, (("eta1", 0.58),),
        role="diagnostic", note="sensitivity: eta1 ten times the printed value (NOT the paper's)"),
    Run("t1_paper_near_upright", "lai2011_table1", "paper", None, 12.0, role="diagnostic",
        note="LQR catch near the upright, printed switching", x0=NEAR_UPRIGHT),
    Run("t1_latched_near_upright", "lai2011_table1", "latched", None, 12.0, role="diagnostic",
        note="same start, hysteresis", x0=NEAR_UPRIGHT),
)


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(b), 1e-12)


def _matrix_md(name: str, ours: np.ndarray, paper: np.ndarray, digits: int = 4) -> str:
    lines = [f"| {name} row | ours | paper (printed) | max rel. error |", "|---|---|---|---|"]
    for i, (r_ours, r_paper) in enumerate(zip(ours, paper, strict=True)):
        mask = np.abs(r_paper) > 0
        err = float(_rel(r_ours[mask], r_paper[mask]).max()) if mask.any() else 0.0
        fmt = "[" + ", ".join(f"{v:.{digits}f}" for v in r_ours) + "]"
        fmt_p = "[" + ", ".join(f"{v:.{digits}f}" for v in r_paper) + "]"
        lines.append(f"| {i + 1} | {fmt} | {fmt_p} | {err:.2%} |")
    return "\n".join(lines)


def _v1_decay_rate(model: ArmModel, dt: float, duration: float) -> tuple[float, float]:
    """Average exponential decay rate of V1 = (x3^2 + x6^2)/2 in the posture phase (fit of
    ln V1 against t) for the paper policy from x0, and t at which it was measured."""
    ctrl = make_controller("lai2011", model)
    result = simulate(model, ctrl, X0, EpisodeConfig(duration=duration, dt=dt,
                                                     record_every=max(1, round(1e-2 / dt))))
    x3 = np.pi - np.mod(np.pi - result.q[:, 2], 2 * np.pi)
    v1 = 0.5 * (x3**2 + result.dq[:, 2] ** 2)
    slope = np.polyfit(result.t, np.log(v1), 1)[0]
    return float(-slope), duration


def _pumping_rate(model: ArmModel, eta2: float) -> float:
    """|lambda| of law (19) at x0: tau1 = -eta2 (E - E0) x4 feeds x4 back through A1 = (M^-1)_11
    with gain eta2 |E - E0| A1 (negative damping while E < E0)."""
    q0, dq0 = np.array(X0[:3]), np.array(X0[3:])
    _, gin = model.control_affine(q0, dq0)
    err = float(model.energy(q0, dq0) - model.upright_energy)
    return eta2 * abs(err) * float(gin[0, 0])


def _balance_phase(t: np.ndarray, q: np.ndarray, dq: np.ndarray, effort: np.ndarray,
                   entered: float, balanced: bool) -> dict[str, Any]:
    """What happens from the first entry into Sigma2 on: the raw state at the entry, the
    largest distance of each absolute angle from the upright (eq. (8)'s measure), the peak
    applied torques (``effort``: the active joints' columns), and the time from which the
    wrapped state stays below SETTLED to the end (None unless the run ends balanced)."""
    if not math.isfinite(entered):
        return {"balance_entry_state": None, "balance_excursion": None,
                "peak_effort_balance": None, "settled_at": None}
    after = t >= entered - 1e-9
    first = int(np.argmax(after))
    x = np.concatenate([q, dq], axis=1)
    x[:, :3] = wrap_angle(x[:, :3])
    outside = np.flatnonzero(np.max(np.abs(x), axis=1) >= SETTLED)
    settled: float | None = None
    if balanced and (outside.size == 0 or outside[-1] + 1 < t.size):
        settled = float(t[outside[-1] + 1]) if outside.size else float(t[0])
    return {"balance_entry_state": [*q[first].tolist(), *dq[first].tolist()],
            "balance_excursion": absolute_angle_distances(q[after]).max(axis=0).tolist(),
            "peak_effort_balance": np.abs(effort[after]).max(axis=0).tolist(),
            "settled_at": settled}


def _longest_interval(summary: dict[str, Any], mode: str) -> float:
    """Longest stay in ``mode`` (s) from the transitions of a summary."""
    transitions = summary["transitions"]
    longest = 0.0
    for i, tr in enumerate(transitions):
        if tr["to"] == mode:
            end = (transitions[i + 1]["time"] if i + 1 < len(transitions)
                   else summary["duration_s"])
            longest = max(longest, end - tr["time"])
    return longest


def _sweep_section(sweeps: dict[str, dict[str, Any]]) -> str:
    lines = [
        "## 4. Over the whole circle: success maps of the printed law\n",
        f"`armctl sweep` equivalent: Table 1, unlimited torque, printed gains, "
        f"{SWEEP_POINTS} x {SWEEP_POINTS} starts q1(0), q3(0) in [-pi, pi) (zero velocity, "
        f"q2(0) = 0; includes the hanging rest [pi, 0, 0, 0, 0, 0]), {SWEEP_DURATION:.0f} s "
        "each, vectorized batch simulation (same plant and law as the episodes). "
        "`latched_safety` is `latched` with the opt-in safety exit safety_angle = pi/3 (not in "
        "the paper; the former default). 'entered Sigma2': trajectories that entered the "
        "balance mode at least once; 'failed catches': of those, not balanced at the end; "
        "'diverged': the state left the finite range (abs(x) > 1e6).\n",
        "| policy | success rate | median time to balance (s) | hanging rest balanced | "
        "entered Sigma2 | failed catches | diverged | peak tau1 median / max (N m) | "
        "peak tau3 median / max (N m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for policy, s in sweeps.items():
        lines.append(
            f"| {policy} | {s['success_rate']:.1%} ({s['successes']}/{s['count']}) | "
            f"{_fmt(s['median_time_to_balance'])} | {_fmt(s['hanging_rest_balanced'])} | "
            f"{s['entered_balance']} | {s['failed_catches']} | "
            f"{s['diverged']} | {s['peak_effort_median'][0]:.0f} / {s['peak_effort_max'][0]:.0f} "
            f"| {s['peak_effort_median'][1]:.0f} / {s['peak_effort_max'][1]:.0f} |")
    lines.append("")
    kept, exit_ = sweeps.get("latched"), sweeps.get("latched_safety")
    if kept is not None and exit_ is not None:
        lines.append(
            f"Keeping balance once entered (`latched`, the paper's structure) balances "
            f"{kept['successes']} starts against {exit_['successes']} with the opt-in exit"
            + (": catches the exit aborted converge" if kept["successes"] > exit_["successes"]
               else "") + ". The price: a catch that fails is not handed "
            f"back to the swing-up. {kept['failed_catches']} of {kept['entered_balance']} "
            "trajectories that entered Sigma2 are not balanced at the end, and with unlimited "
            f"torque the LQR's feedback far from the upright drives {kept['diverged']} of them "
            "out of the finite range (peak torques up to "
            f"{kept['peak_effort_max'][0]:.0f} / {kept['peak_effort_max'][1]:.0f} N m); with "
            f"the exit: {exit_['failed_catches']} failed catches, {exit_['diverged']} diverged, "
            f"peaks up to {exit_['peak_effort_max'][0]:.0f} / "
            f"{exit_['peak_effort_max'][1]:.0f} N m.\n")
    for policy in sweeps:
        lines.append(f"![success map, {policy}](figures/lai2011_sweep_{policy}.png)\n")
    if not all(s["hanging_rest_balanced"] for s in sweeps.values()):
        lines.append("At the hanging rest q3 = dq3 = 0 already satisfies eq. (10) but x4 = 0 and "
                     "F3 = 0, so laws (19) and (13) give tau1 = tau3 = 0 at an equilibrium: the "
                     "energy never rises.\n")
    return "\n".join(lines) + "\n"


def _changes_section(summaries: dict[str, dict[str, Any]],
                     sweeps: dict[str, dict[str, Any]]) -> str:
    """Issue 15: which conclusions drawn from `latched` runs depended on the former safety exit.

    A run without the exit is identical to the run with it up to the first time, in balance,
    an absolute angle is farther than SAFETY_ANGLE from the upright; so the exit changed a run
    exactly when its balance-phase excursion exceeds SAFETY_ANGLE."""
    lines = [
        "## 5. What changed with issue 15 (no exit from Sigma2)\n",
        "Until issue 15 the `latched` policy also left balance, back to the swing-up, when an "
        f"absolute angle got farther than safety_angle = pi/3 = {SAFETY_ANGLE:.3f} rad from the "
        "upright. That rule is not in the paper and is now opt-in (default inf). A run without "
        "the exit is identical to one with it until, in balance, an absolute angle first passes "
        "pi/3; each `latched` run of this report, checked that way:\n",
    ]
    for run in RUNS:
        if run.policy != "latched" or dict(run.extra).get("safety_angle") is not None:
            continue
        s = summaries[run.key]
        excursion = s["balance_excursion"]
        if excursion is None:
            verdict = "unchanged: Sigma2 is never entered, the exit cannot act"
        elif max(excursion) <= SAFETY_ANGLE:
            verdict = (f"unchanged: in balance the absolute angles stay within "
                       f"{max(excursion):.2f} rad of the upright, the exit would not fire")
        else:
            verdict = (f"**changed**: in balance an absolute angle reaches {max(excursion):.2f} "
                       f"rad, the exit would have left balance; now balanced at the end: "
                       f"{_fmt(s['balanced'])}"
                       + (f" (wrapped abs(x) < {SETTLED:g} from {_fmt(s['settled_at'])} s)"
                          if s["balanced"] else ""))
        lines.append(f"- {run.label}: {verdict}.")
    lat, old = summaries["t1_latched_unlimited"], summaries["t1_latched_safety"]
    lines.append("")
    lines.append(
        "Conclusions that changed: the verdict's 'balanced' row (the `latched` unlimited run "
        f"balances: {_fmt(lat['balanced'])}; with the exit: {_fmt(old['balanced'])}, final max "
        f"abs(x) {old['final_state_max_abs']:.3g}), reason (4) of the verdict (it was the "
        "exit's abort, not the LQR's region of attraction), section 3.4 and the `latched` row "
        "of the success map (section 4"
        + (f": {sweeps['latched']['successes']} successes, {sweeps['latched']['diverged']} "
           f"diverged; with the exit {sweeps['latched_safety']['successes']} and "
           f"{sweeps['latched_safety']['diverged']}" if "latched_safety" in sweeps else "")
        + "). Unchanged: everything measured before Sigma2 is first entered -- the posture "
        "times, the pumping times and the pumping peak torques of section 3.3 (overall peaks "
        f"{_peak_pair(lat['peak_effort'])} N m; the LQR's own peaks "
        f"{_peak_pair(lat['peak_effort_balance'])} N m) -- and every `paper`-policy run "
        "(the exit never applied to it).\n")
    return "\n".join(lines) + "\n"


def _peak_pair(peaks: list[float] | None) -> str:
    """'tau1 / tau3' of a pair of peak torques (N m), or 'n/a'."""
    return "n/a" if peaks is None else f"{peaks[0]:.0f} / {peaks[1]:.0f}"


def _fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "never"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def main(out_dir: Path) -> int:
    out_dir = Path(out_dir)
    figures = out_dir / "figures"
    runs_dir = out_dir / "runs"
    for d in (figures, runs_dir):
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
    started = time.perf_counter()
    table1 = ArmModel.from_preset("lai2011_table1")
    ctrl1 = Lai2011Controller(table1)
    a, b = ctrl1.linearization
    k = ctrl1.gain
    closed = np.linalg.eigvals(a - b @ k)

    summaries: dict[str, dict[str, Any]] = {}
    for run in RUNS:
        model = ArmModel.from_preset(run.preset)
        params = {"policy": run.policy, **dict(run.extra)}
        ctrl = make_controller("lai2011", model, params, run.limits)
        run_dir = runs_dir / run.key
        summary = run_episode(model, ctrl, run.x0, EpisodeConfig(duration=run.duration), run_dir,
                              PlantConfig(torque_limits=run.limits), plots=False)
        plot_bag(run_dir / "bag", figures, model, prefix=f"lai2011_{run.key}_",
                 title=run.label)
        # Largest E - E0 while the pumping law acts (first pumping entry to first balance entry).
        data = read_bag(run_dir / "bag")
        error = model.energy(data.position, data.velocity) - model.upright_energy
        entered = summary["mode_entered_at"]
        begin = entered["pumping"] if entered["pumping"] is not None else math.inf
        end = entered["balance"] if entered["balance"] is not None else math.inf
        pumping = (data.joint_t >= begin) & (data.joint_t <= end)
        summary["max_energy_error_pumping"] = (float(np.max(error[pumping])) if pumping.any()
                                               else None)
        summary.update(_balance_phase(data.joint_t, data.position, data.velocity,
                                      data.effort[:, model.active_index], end,
                                      summary["balanced"]))
        summary["max_abs_velocity"] = float(np.max(np.abs(data.velocity)))
        summaries[run.key] = summary
        print(f"  {run.key}: balanced={summary['balanced']} "
              f"t_pump={summary['mode_entered_at']['pumping']} "
              f"t_bal={summary['mode_entered_at']['balance']}")

    sweeps: dict[str, dict[str, Any]] = {}
    grid = SweepGrid(("q1", "q3"), (SWEEP_POINTS, SWEEP_POINTS))
    for name, params in SWEEPS.items():
        result = run_sweep(table1, "lai2011", params, None, PlantConfig(),
                           grid.states(), EpisodeConfig(duration=SWEEP_DURATION),
                           progress=False)
        plot_success_map(figures / f"lai2011_sweep_{name}.png", grid, result,
                         f"lai2011 ({name}), Table 1, unlimited: success "
                         f"{result.balanced.mean():.1%} of {result.balanced.size}")
        hanging = np.flatnonzero(np.isclose(np.cos(result.x0[:, 0]), -1.0)
                                 & np.isclose(result.x0[:, 2], 0.0))
        entered = np.isfinite(result.first_balance)
        sweeps[name] = {**sweep_summary(result),
                        "hanging_rest_balanced": bool(result.balanced[hanging].all()),
                        "entered_balance": int(entered.sum()),
                        "failed_catches": int((entered & ~result.balanced).sum())}
        print(f"  sweep {name}: success {result.balanced.mean():.1%}")

    rate_1k, horizon = _v1_decay_rate(table1, 1e-3, 20.0)
    rate_10k, _ = _v1_decay_rate(table1, 1e-4, 20.0)
    eta1 = float(ctrl1.params["eta1"])
    v1_0 = 0.5 * (X0[2] ** 2)
    rho1, rho2 = ctrl1.setup.regions.rho1, ctrl1.setup.regions.rho2
    # dV1/dt = -eta1 x6^2 >= -2 eta1 V1, so V1(t) >= V1(0) exp(-2 eta1 t); Sigma12 needs
    # V1 <= (rho1^2 + rho2^2)/2.
    t1_bound = math.log(v1_0 / (0.5 * (rho1**2 + rho2**2))) / (2 * eta1)
    v1_at_claim = v1_0 * math.exp(-2 * eta1 * CLAIMS["t1"])
    pump = {name: _pumping_rate(ArmModel.from_preset(name), 5.0)
            for name in ("lai2011_table1", "lai2011_table2")}

    text = _report(a, b, k, closed, summaries, rate_1k, rate_10k, horizon, eta1, t1_bound,
                   v1_at_claim, rho1, rho2, pump, time.perf_counter() - started)
    text = text.replace(_SWEEP_MARK, _sweep_section(sweeps))
    text = text.replace(_CHANGES_MARK, _changes_section(summaries, sweeps))
    (out_dir / "reproduction-lai2011.md").write_text(text)
    print(f"wrote {out_dir / 'reproduction-lai2011.md'}")
    return 0


def _report(a: np.ndarray, b: np.ndarray, k: np.ndarray, closed: np.ndarray,
            summaries: dict[str, dict[str, Any]], rate_1k: float, rate_10k: float,
            horizon: float, eta1: float, t1_bound: float, v1_at_claim: float, rho1: float,
            rho2: float, pump: dict[str, float], elapsed: float) -> str:
    s1 = summaries["t1_paper_unlimited"]
    lat = summaries["t1_latched_unlimited"]
    lat_sat = summaries["t1_latched_sat"]
    sens = summaries["t1_latched_eta1"]
    t2l = summaries["t2_latched_unlimited"]
    a_err = float(np.max(np.abs(a - PAPER_A)))
    k_rel = _rel(k, -PAPER_F)
    out: list[str] = []
    w = out.append
    w("# Reproduction: Lai, Zhang & Wu (2011), energy decoupling control of a 3-link arm\n")
    w("Generated by `armctl reproduce lai2011 --out DIR` (arm_experiments/reproduce_lai2011.py); "
      "every measured number below comes from that run (RK4 with zero-order hold at dt = 1 ms, "
      "controller at 1 kHz, x0 = [pi, 0, pi/8, 0, 0, 0], printed gains eta1 = 0.058, eta2 = 5.0, "
      "lambda1..3 = pi/6, lambda4 = 0.5 J, rho1 = 1e-4 rad, rho2 = 1e-6 rad/s, Q = I6, R = I2). "
      f"Wall time of the whole reproduction: {elapsed:.0f} s.\n")
    w("Reproduce: `armctl reproduce lai2011 --out DIR` (wall time above). Single runs: "
      "`armctl episode --preset lai2011_table1 --controller lai2011 "
      "--duration 100 [--torque-limit 30,40] [--set policy=latched] [--set safety_angle=1.0472] "
      "[--set eta1=0.58] --out DIR` "
      "writes DIR/summary.json, DIR/bag (MCAP) and the plots; `armctl sweep --points 20 --out "
      "DIR` maps the success over q1(0) x q3(0).\n")
    w("## Verdict\n")
    w("Three runs of the printed law from x0 (Table 1, printed gains): the `paper` policy "
      "(regions re-evaluated every step, as printed) and the `latched` policy (pumping kept "
      "once Sigma12 was entered; balance kept once Sigma2 was entered, as in the paper's "
      "structure, which has no exit from Sigma2), unlimited and saturated at 30 / 40 N m. "
      "A claim counts as reproduced if one of them meets it.\n")
    t_pump = s1["mode_entered_at"]["pumping"]
    b_err = float(np.max(_rel(b[3:], PAPER_B[3:])))
    a_rel = float(np.max(_rel(a[3:][PAPER_A[3:] != 0], PAPER_A[3:][PAPER_A[3:] != 0])))
    verdict_runs = (s1, lat, lat_sat)

    def yes(flag: bool) -> str:
        return "yes" if flag else "**no**"

    def entered(s: dict[str, Any], mode: str) -> str:
        value = s["mode_entered_at"][mode]
        return "never" if value is None else f"{value:.2f} s"

    def outcome(s: dict[str, Any]) -> str:
        if s["balanced"]:
            return (f"balanced: Sigma2 at {_fmt(s['time_to_balance'])} s, wrapped abs(x) < "
                    f"{SETTLED:g} from {_fmt(s['settled_at'])} s")
        return f"not balanced at {s['duration_s']:.0f} s"

    def torque_cell(s: dict[str, Any], joint: int) -> str:
        return f"{s['peak_effort'][joint]:.1f} N m"

    def torque_verdict(joint: int, bound: float) -> str:
        balancing = [s for s in verdict_runs if s["balanced"]]
        if any(s["peak_effort"][joint] < bound for s in balancing):
            return "yes"
        if balancing:
            return (f"**no**: the run that balances peaks at "
                    f"{min(s['peak_effort'][joint] for s in balancing):.0f} N m")
        return "**no**: no run within the bound swings up"

    def timing_verdict(mode: str, claim: float) -> str:
        times = [s["mode_entered_at"][mode] for s in verdict_runs]
        return yes(any(v is not None and abs(v - claim) < 1.0 for v in times))

    long_sat = summaries["t1_latched_sat_long"]
    w("| claim (Lai 2011 section 5) | paper | `paper` policy, unlimited | `latched`, unlimited "
      "| `latched`, saturated 30/40 | reproduced? |")
    w("|---|---|---|---|---|---|")
    w(f"| posture phase ends (Sigma12 entered), t1 | {CLAIMS['t1']} s | "
      + " | ".join(entered(s, "pumping") for s in verdict_runs)
      + f" | {timing_verdict('pumping', CLAIMS['t1'])} |")
    w(f"| balance region entered, t2 | {CLAIMS['t2']} s | "
      + " | ".join(entered(s, "balance") for s in verdict_runs[:2])
      + f" | {entered(lat_sat, 'balance')} ({long_sat['duration_s']:.0f} s run: "
      f"{entered(long_sat, 'balance')})"
      + f" | {timing_verdict('balance', CLAIMS['t2'])} |")
    in_time = any(s["balanced"] and s["time_to_balance"] <= CLAIMS["done_within"]
                  for s in verdict_runs)
    w("| balanced within | 25 s | " + " | ".join(outcome(s) for s in verdict_runs)
      + f" | {yes(in_time)} |")
    w("| peak abs(tau1) | < 30 N m | " + " | ".join(torque_cell(s, 0) for s in verdict_runs)
      + f" | {torque_verdict(0, CLAIMS['tau1_max'])} |")
    w("| peak abs(tau3) | < 40 N m | " + " | ".join(torque_cell(s, 1) for s in verdict_runs)
      + f" | {torque_verdict(1, CLAIMS['tau3_max'])} |")
    a_norm = float(np.linalg.norm(a - PAPER_A) / np.linalg.norm(PAPER_A))
    b_norm = float(np.linalg.norm(b - PAPER_B) / np.linalg.norm(PAPER_B))
    k_norm = float(np.linalg.norm(k + PAPER_F) / np.linalg.norm(PAPER_F))
    w(f"| A, B (corrected M23) | printed | relative error (Frobenius) A {a_norm:.2%}, B "
      f"{b_norm:.2%}; largest entrywise: A {a_rel:.2%} (abs. {a_err:.3f}), B {b_err:.2%} | "
      f"(same model) | (same model) | {yes(max(a_norm, b_norm) < 0.01)} |")
    w(f"| F = -K (LQR, Q = I6, R = I2) | printed | relative error (Frobenius) {k_norm:.2%}; "
      f"largest entrywise {k_rel.max():.1%} (on a small entry) | (same gain) | (same gain) | "
      f"{yes(k_norm < 0.01)} |\n")
    long_entry = long_sat["mode_entered_at"]["balance"]
    sat_reason = (
        "saturated at 30 / 40 N m the pumping does not bring the arm into Sigma2 within "
        f"{lat_sat['duration_s']:.0f} s"
        if lat_sat["mode_entered_at"]["balance"] is None else
        f"saturated at 30 / 40 N m Sigma2 is entered at "
        f"{_fmt(lat_sat['mode_entered_at']['balance'])} s") + (
        f" (first entry at {_fmt(long_entry)} s in a {long_sat['duration_s']:.0f} s run)"
        if long_entry is not None and lat_sat["mode_entered_at"]["balance"] is None else "") + (
        ", and the saturated LQR does not hold the arm there" if not long_sat["balanced"]
        and long_entry is not None else "")
    catch = (f", the LQR catch from the state in which pumping hands over to Sigma2, and so, "
             f"with hysteresis and unlimited torque, the whole sequence with the printed gains "
             f"(posture ends at {_fmt(lat['mode_entered_at']['pumping'])} s, "
             f"Sigma2 is entered at {_fmt(lat['mode_entered_at']['balance'])} s, the LQR "
             f"catches and the wrapped state is below {SETTLED:g} from "
             f"{_fmt(lat['settled_at'])} s on)" if lat["balanced"] else
             "; with hysteresis and the printed gains the unlimited run does not balance")
    w("What is reproduced: the model (A, B), the LQR gain (F = -K), the Lyapunov property of law "
      "(13) (V1 decreases), the energy pumping of law (19) (once it is allowed to act it brings "
      f"E to E0 in a few seconds, as in the paper's 15.85 s -> 19.32 s){catch}. What is not: the "
      "timings and the torque bounds. The reasons, measured below, are (1) eta1 = 0.058 is far "
      "too small for t1 = 15.85 s, (2) the `paper` switching leaves Sigma12 one step after "
      "entering it, (3) law (19) with eta2 = 5 demands hundreds to thousands of N m, and the "
      f"LQR catch itself peaks at {_peak_pair(lat['peak_effort_balance'])} N m, (4) {sat_reason} "
      "(section 3.4). An earlier "
      "version of this report gave as reason (4) that entering Sigma2 does not imply being in "
      "the LQR's region of attraction: that was caused by this project's safety exit (not in "
      "the paper), which aborted a catch that converges (section 3.4).\n")

    w("## 1. Linearization and LQR gain (eqs. (21)-(24))\n")
    w("A, B from `ArmModel.linearize()` at the upright (complex-step, exact to rounding) with "
      "Table 1 and g = 9.8, using the Lagrangian M23 = theta4 + theta6 cos q3 (the printed "
      "theta4 + 2 theta6 cos q3 is a misprint, see docs of arm_model).\n")
    w(_matrix_md("A", a[3:], PAPER_A[3:]))
    w("")
    w(_matrix_md("B^T", b.T, PAPER_B.T))
    w("")
    w("K = R^-1 B^T P from python-control `lqr(A, B, I6, I2)`; the paper prints F with the "
      "opposite sign (its u = -F x is stabilizing only as u = +F x), so we compare K with -F:\n")
    w(_matrix_md("K", k, -PAPER_F, digits=3))
    w("")
    w("Closed-loop eigenvalues of A - B K (all in the open left half plane): "
      + ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" for z in sorted(closed, key=lambda z: z.real))
      + ".\n")

    w("## 2. All runs\n")
    w("t_pump / t_bal: first entry into Sigma12 / Sigma2. 'balanced': in the balance mode and "
      "in Sigma2 at the end. 'time to balance': the last entry into the balance mode, if "
      f"balanced. 'settled at': from then on the wrapped max abs(x) stays below {SETTLED:g} "
      "to the end of the run. Peak torques are the applied torques (the plant saturates). "
      "Runs last 100 s unless the label says otherwise.\n")
    w("| run | role | t_pump (s) | t_bal (s) | balanced | time to balance (s) | settled at (s) "
      "| peak tau1 | peak tau3 | saturated fraction | transitions | final max abs(x) | "
      "final E-E0 (J) | diverged at |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run in RUNS:
        s = summaries[run.key]
        w(f"| {run.label} | {run.role}{': ' + run.note if run.note else ''} | "
          f"{_fmt(s['mode_entered_at']['pumping'])} | {_fmt(s['mode_entered_at']['balance'])} | "
          f"{_fmt(s['balanced'])} | {_fmt(s['time_to_balance'])} | {_fmt(s['settled_at'])} | "
          f"{s['peak_effort'][0]:.1f} | {s['peak_effort'][1]:.1f} | "
          f"{s['saturated_fraction'][0]:.3f} / {s['saturated_fraction'][1]:.3f} | "
          f"{s['transition_count']} | {s['final_state_max_abs']:.3g} | "
          f"{s['final_energy_error']:.3g} | {_fmt(s['diverged_at'], 3)} |")
    w("")
    for run in RUNS:
        w(f"**{run.label}** ({run.role}):\n")
        w(f"![energy and torques](figures/lai2011_{run.key}_energy_torques.png)\n")
        w(f"![angles](figures/lai2011_{run.key}_angles.png)\n")

    w("## 3. Why the paper's timings are not reproduced\n")
    w("### 3.1 The posture phase cannot end at t1 = 15.85 s with eta1 = 0.058\n")
    w("Law (13) makes the link-3 error an exact damped oscillator, x3'' = -x3 - eta1 x3' "
      "(natural frequency 1 rad/s, damping ratio eta1/2 = 0.029). Hence dV1/dt = -eta1 x6^2 >= "
      "-2 eta1 V1 and V1(t) >= V1(0) exp(-2 eta1 t). Condition (10) needs |x3| <= rho1 and "
      f"|x6| <= rho2, i.e. V1 <= (rho1^2 + rho2^2)/2 = {0.5 * (rho1**2 + rho2**2):.3g}. From "
      f"V1(0) = (pi/8)^2/2 = {0.5 * X0[2] ** 2:.4f} this takes at least **{t1_bound:.0f} s** in "
      f"continuous time; at t = 15.85 s, V1 >= {v1_at_claim:.3g}, i.e. |x3| or |x6| is still of "
      f"order {math.sqrt(2 * v1_at_claim):.2f}.\n")
    w(f"The simulation ends the posture phase earlier (t_pump = {_fmt(t_pump)} s at 1 kHz) "
      "because the zero-order hold adds damping: (13) cancels F3 with a value that is up to "
      "one step old; the stiffness of F3 in x3 (A[6,3] = 88 1/s^2 at the upright) acting "
      "through that half-step delay behaves as extra damping. Measured average decay "
      f"rate of V1 over the first {horizon:.0f} s: **{rate_1k:.3f} 1/s at 1 kHz** and "
      f"**{rate_10k:.3f} 1/s at 10 kHz**, against eta1 = {eta1} 1/s for the exact law. The "
      "continuous-time law is slower still, so no integration step makes t1 = 15.85 s.\n")
    w(f"With eta1 = 0.58 (ten times the printed value; a sensitivity run, not the paper's "
      f"gain) the posture phase ends at {_fmt(sens['mode_entered_at']['pumping'])} s and the "
      f"balance region is reached at {_fmt(sens['mode_entered_at']['balance'])} s, close to the "
      "paper's 15.85 s and 19.32 s; the printed 0.058 may be a misprint, but we cannot tell.\n")
    w("### 3.2 The printed switching leaves Sigma12 immediately\n")
    w("Sigma12 (eq. (10)) is the thin set |x3| <= 1e-4 rad and |x6| <= 1e-6 rad/s. With the "
      "conditions re-evaluated every step (`paper` policy), the first pumping torque changes "
      "F3 faster than a sampled (13) can cancel, |x6| exceeds 1e-6 within one 1 ms step, and the "
      "state is back in Sigma11 where tau1 = 0. Table 1, `paper`: "
      f"{s1['transition_count']} mode changes, the longest pumping interval lasted "
      f"{_longest_interval(s1, 'pumping') * 1e3:.0f} ms, "
      f"E - E0 at the end {s1['final_energy_error']:.1f} J "
      f"(E0 = {ArmModel.from_preset('lai2011_table1').upright_energy:.2f} J). "
      "In continuous time the residual would vanish, so the paper's Simulink run may have stayed "
      "in Sigma12; a sampled controller needs hysteresis (`latched`).\n")
    w("### 3.3 Law (19) with eta2 = 5 needs far more than 30 N m\n")
    entered_pump = lat["mode_entered_at"]["pumping"]
    entered_bal = lat["mode_entered_at"]["balance"]
    pump_time = (f"{entered_bal - entered_pump:.2f}"
                 if entered_pump is not None and entered_bal is not None else "forever")
    w("While E < E0, tau1 = -eta2 (E - E0) x4 is *negative damping* of link 1 with rate "
      "eta2 abs(E - E0) (M^-1)_11. At x0 that rate is "
      f"{pump['lai2011_table1']:.0f} 1/s for Table 1 and {pump['lai2011_table2']:.0f} 1/s for "
      f"Table 2: while E is far below E0 the link-1 velocity grows e-fold every "
      f"{1e3 / pump['lai2011_table1']:.1f} ms (Table 1). With hysteresis (Table 1, "
      f"`latched`, unlimited) pumping takes {pump_time} s "
      f"(the paper: 19.32 - 15.85 = 3.47 s) but the "
      f"peak torques are {lat['peak_effort'][0]:.0f} N m and {lat['peak_effort'][1]:.0f} N m, "
      f"and the sampled loop overshoots E0 while pumping: max E - E0 = "
      f"{_fmt(lat['max_energy_error_pumping'], 1)} J "
      f"({_fmt(sens['max_energy_error_pumping'], 1)} J in the eta1 = 0.58 run), although "
      "V2 = (E - E0)^2/2 "
      "is non-increasing for the continuous law (eq. (19); the tests check it at dt = 0.1 ms). "
      + (f"Saturated at 30/40 N m (Table 1, `latched`) the arm spins through the upright "
         f"without meeting Sigma2 within {lat_sat['duration_s']:.0f} s (final E - E0 = "
         f"{lat_sat['final_energy_error']:.1f} J; see section 3.4 for the longer run). "
         if lat_sat["mode_entered_at"]["balance"] is None else
         f"Saturated at 30/40 N m (Table 1, `latched`) Sigma2 is entered at "
         f"{_fmt(lat_sat['mode_entered_at']['balance'])} s (balanced at the end: "
         f"{_fmt(lat_sat['balanced'])}). ")
      + f"For Table 2 the rate times dt is "
      f"{pump['lai2011_table2'] * 1e-3:.2f}, beyond RK4's real-axis stability limit "
      f"{RK4_REAL_AXIS_LIMIT} (Table 1: {pump['lai2011_table1'] * 1e-3:.2f}), so at 1 kHz the "
      f"closed loop diverges as soon as pumping starts (diverged at "
      f"{_fmt(t2l['diverged_at'], 3)} s); the law is numerically stiff, not just strong.\n")
    w("### 3.4 Kept in charge, the LQR catches what the pumping hands over (unlimited)\n")
    safety = summaries["t1_latched_safety"]
    left = next((tr for tr in safety["transitions"] if tr["from"] == "balance"), None)
    entry = lat["balance_entry_state"]
    excursion = lat["balance_excursion"]
    if entry is not None and excursion is not None:
        w("The paper's structure has no way out of Sigma2: once the balance region (8) is "
          "entered the LQR (24) is the last phase, and the `latched` policy keeps it. In the "
          "Table 1 `latched` unlimited run Sigma2 is entered at "
          f"{_fmt(lat['mode_entered_at']['balance'])} s in the state x = ["
          + ", ".join(f"{v:.4f}" for v in entry) + "] (raw angles). While the LQR catches the "
          "arm, the absolute angles q1, q1 + q2, q1 + q2 + q3 reach "
          + ", ".join(f"{v:.2f}" for v in excursion)
          + f" rad from the upright (pi/6 = {math.pi / 6:.3f} bounds them only on entry); the "
          f"LQR's applied torques peak at {_peak_pair(lat['peak_effort_balance'])} N m "
          f"(tau1 / tau3) in this phase; balanced at the end: {_fmt(lat['balanced'])}, wrapped "
          f"abs(x) < {SETTLED:g} from {_fmt(lat['settled_at'])} s on, final max abs(x) = "
          f"{lat['final_state_max_abs']:.2g}.\n")
    w(f"The same run with the opt-in safety exit at safety_angle = pi/3 = {SAFETY_ANGLE:.3f} rad "
      "(not in the paper; it was this project's default for the `latched` policy until issue "
      "15) "
      + (f"leaves balance at {left['time']:.3f} s ({left['condition']}) and ends not balanced "
         f"(balanced: {_fmt(safety['balanced'])}, final max abs(x) = "
         f"{safety['final_state_max_abs']:.3g}, final E - E0 = "
         f"{safety['final_energy_error']:.3g} J). The earlier version of this report read that "
         "abort as \"entering Sigma2 does not imply being in the LQR's region of attraction\"; "
         "the abort was the exit rule's, not the law's." if left is not None else
         f"does not leave balance (balanced: {_fmt(safety['balanced'])}).") + "\n")
    w("The caveat stays true in general: eq. (8) bounds the angles (pi/6 each) and the energy "
      "(0.5 J) but not the velocities, and within those bounds up to beta (1 - cos(pi/6)) ~ "
      "6 J of kinetic energy is allowed, so Sigma2 is not known to lie inside the LQR's region "
      "of attraction. The saturated `latched` run, continued to "
      f"{long_sat['duration_s']:.0f} s, "
      + (f"enters Sigma2 at {_fmt(long_sat['mode_entered_at']['balance'])} s; "
         + ("the saturated LQR holds it (wrapped abs(x) < "
            f"{SETTLED:g} from {_fmt(long_sat['settled_at'])} s)" if long_sat["balanced"] else
            "the saturated LQR does not hold the arm, and since the balance mode is kept, "
            "its feedback, far from the upright, keeps driving the arm: at the end "
            f"E - E0 = {long_sat['final_energy_error']:.3g} J and the largest joint speed "
            f"reached is {long_sat['max_abs_velocity']:.0f} rad/s (no exit, by the paper's "
            "structure; the opt-in safety exit would hand the arm back to the swing-up instead)")
         if long_sat["mode_entered_at"]["balance"] is not None else
         "never enters Sigma2") + ".\n")
    near_paper = summaries["t1_paper_near_upright"]
    near_latched = summaries["t1_latched_near_upright"]
    drop = next((tr for tr in near_paper["transitions"] if tr["from"] == "balance"), None)
    w("The energy band of eq. (8) can also *drop* a catch that the LQR would complete: from "
      f"x0 = {list(NEAR_UPRIGHT)} (inside Sigma2) the LQR transient changes E, and with the "
      "printed switching "
      + (f"Sigma2 is left at {drop['time']:.3f} s ({drop['condition']}), tau1 = 0 and the arm "
         f"falls (balanced: {_fmt(near_paper['balanced'])})" if drop is not None
         else f"the LQR stays in charge (balanced: {_fmt(near_paper['balanced'])})")
      + f"; with hysteresis the same LQR settles (balanced: {_fmt(near_latched['balanced'])}, "
      f"final max abs(x) = {near_latched['final_state_max_abs']:.2g}).\n")
    w(_SWEEP_MARK)
    w(_CHANGES_MARK)
    w("## Torque-limited controller (issue 7)\n")
    w("The printed law does not meet the paper's torque claims (above). The `torque_limited` "
      "controller of issue 7, designed for the 30 / 40 N m limits, and its measurements are "
      "documented in [torque-limited.md](torque-limited.md); its section 4 holds the "
      "comparison measured in one run (`armctl reproduce torque_limited`): the printed law "
      "unlimited and saturated at 30 / 40 N m against `torque_limited` -- time to balance, "
      "peak torques, integral of tau^2 and success rate over 400 initial states.\n")
    return "\n".join(out) + "\n"
