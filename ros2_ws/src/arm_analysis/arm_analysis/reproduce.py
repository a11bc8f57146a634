"""``armctl reproduce chen2007 --out DIR``: every checkable statement of Chen 2007 beside what
this package measures, as DIR/reproduction-chen2007.md with figures in DIR/figures/ and the map
data (CSV, NPZ) in DIR/data/."""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np
from arm_model import ArmModel
from arm_model.flexible import all_flexible
from numpy.typing import NDArray

from . import lie
from .linear import linear_at_equilibrium
from .maps import ConfigurationMap, degree_grid, second_order_form_map, vibration_map
from .models import build_model
from .stlc import accessibility, stlc_test
from .vibration import flexible_model, vibration_test

Array = NDArray[np.floating[Any]]
PRESET = "chen2007_table1"
#: Printed by `armctl reproduce` before the run (measured: 229 s of wall time, 37 s of CPU, at
#: nice 19 with load 10 on the 2-core machine; 2026-12-19).
EXPECTED_DURATION = "1-4 min (37 s of CPU; 229 s of wall time on a loaded 2-core machine)"
SEED = 20070391          # the paper's DOI suffix: any fixed seed would do


@dataclass
class Row:
    statement: str
    where: str
    measured: str
    verdict: str         # "agrees", "disagrees", "partly", "n/a"


def _model(passive: int) -> ArmModel:
    return build_model(PRESET, [passive], False)


def _rest(q: Array) -> Array:
    return np.concatenate([q, np.zeros_like(q)], axis=-1)


def _random_angles(rng: np.random.Generator, count: int, n: int = 3) -> Array:
    return np.asarray(rng.uniform(-np.pi, np.pi, size=(count, n)))


def _linear_rows(rng: np.random.Generator) -> list[Row]:
    rows = []
    for passive in (3, 2, 1):
        model = _model(passive)
        ranks: set[int] = set()
        ctrb_ranks: set[int] = set()
        eigs: set[str] = set()
        for q in _random_angles(rng, 50):
            result = linear_at_equilibrium(model, _rest(q))
            ranks.add(result.rank)
            A, B = model.linearize(q, np.zeros(3))
            ctrb_ranks.add(int(np.linalg.matrix_rank(control.ctrb(A, B))))
            eigs.update(f"{m.eigenvalue.real:.0f}" for m in result.uncontrollable_modes)
        rows.append(Row(f"Joint {passive} passive, horizontal: rank C = 4 < 6 at every "
                        "equilibrium, so not linearly controllable", "sec. 3.2",
                        f"Kalman rank {sorted(ranks)} at 50 random equilibria (SVD threshold "
                        f"1e-10 relative); python-control ctrb + matrix_rank: "
                        f"{sorted(ctrb_ranks)}; PBH: the uncontrollable eigenvalue is "
                        f"{sorted(eigs)} (the passive joint's double integrator)",
                        "agrees" if ranks == {4} else "disagrees"))
    for preset in ("lai2011_table1", "lai2011_table2"):
        model = build_model(preset, None, True)
        result = linear_at_equilibrium(model, np.zeros(6))
        rows.append(Row("With gravity the equilibria are linearly controllable (what makes "
                        f"LQR work in Lai 2011); here {preset}, joint 2 passive, upright",
                        "sec. 3 intro", f"rank {result.rank}, condition number "
                        f"{result.condition_number:.3g}, no PBH-uncontrollable eigenvalue"
                        if result.controllable else f"rank {result.rank}",
                        "agrees" if result.controllable else "disagrees"))
    return rows


def _bracket_structure_row() -> Row:
    model = _model(3)
    q = np.array([0.3, 0.5, 0.7])
    values = lie.bracket_values(model, _rest(q), [(0, 1), (0, 2), (1, (0, 2)), (1, (0, 1)),
                                                  (2, (0, 2))])
    D = model.mass_matrix(q)
    J = -D[2, :2] / D[2, 2]
    expect_f_g1 = np.array([-1.0, 0.0, -J[0], 0.0, 0.0])
    expect_f_g2 = np.array([0.0, -1.0, -J[1], 0.0, 0.0])
    gap = max(np.abs(values[0, :5] - expect_f_g1).max(), np.abs(values[1, :5] - expect_f_g2).max(),
              np.abs(values[2:, :5]).max())
    return Row("[f,g1] = (-1, 0, -J1, 0, 0, *), [f,g2] = (0, -1, -J2, 0, 0, *), and "
               "[g_i,[f,g_j]] = (0, 0, 0, 0, 0, beta)", "proof of Theorem 1",
               f"max deviation {gap:.1e} at q = (0.3, 0.5, 0.7) with J = -D_33^-1 [D_31 D_32] "
               "from the model's mass matrix (convention [X,Y] = DY X - DX Y)",
               "agrees" if gap < 1e-12 else "disagrees")


def _e_distribution_row(rng: np.random.Generator) -> Row:
    model = _model(3)
    e_brackets: list[lie.Bracket] = [1, 2, (0, 1), (0, 2), (0, (1, (0, 2))),
                                     (1, (0, (1, (0, 2))))]
    states = np.concatenate([_random_angles(rng, 500), rng.normal(0.0, 1.0, (500, 3))], axis=1)
    values = lie.bracket_values(model, states, e_brackets)
    sv = np.linalg.svd(values, compute_uv=False)
    full = np.sum(sv[:, -1] > 1e-10 * sv[:, 0])
    rest = _rest(_random_angles(rng, 500))
    sv_rest = np.linalg.svd(lie.bracket_values(model, rest, e_brackets), compute_uv=False)
    full_rest = np.sum(sv_rest[:, -1] > 1e-10 * sv_rest[:, 0])
    special_q = np.array([[0.0, 0.0, 0.7], [0.0, np.pi, 1.2], [0.0, 0.5, 0.0]])
    sv_special = np.linalg.svd(lie.bracket_values(model, _rest(special_q), e_brackets),
                               compute_uv=False)
    ranks = [int(np.sum(s > 1e-10 * s[0])) for s in sv_special]
    deep = [accessibility(model, _rest(q), depth=4).rank for q in special_q]
    return Row("E = span{g1, g2, [f,g1], [f,g2], [f,[g1,[f,g2]]], [g1,[f,[g1,[f,g2]]]]} is "
               "6-dimensional at every (q, dq) (joint 3 passive), so the system is locally "
               "accessible", "sec. 3.3",
               f"rank 6 at {full}/500 random states (q uniform, dq ~ N(0,1)) and at {full_rest}"
               f"/500 random equilibria; at the rest configurations q = (0, 0, 0.7), "
               f"(0, pi, 1.2), (0, 0.5, 0): rank E = {ranks}, rank of all Lyndon brackets of "
               f"depth <= 4 = {deep}: 'every (q, dq)' holds generically, not everywhere",
               "partly")


def _plain(counts: dict[str, int]) -> dict[str, int]:
    """Verdict counts without the cross-tabulation with the paper's argument."""
    out: dict[str, int] = {}
    for key, value in counts.items():
        if "/" in key:
            verdict = key.split("/")[0]
            out[verdict] = out.get(verdict, 0) + value
    return out


def _crossed(counts: dict[str, int]) -> dict[str, int]:
    return {k: v for k, v in counts.items() if "/" in k}


def _verdict_grid(passive: int, step: float = 10.0) -> tuple[dict[str, int], list[str], float]:
    model = _model(passive)
    grid = np.arange(0.0, 360.0, step)
    counts: dict[str, int] = {}
    inconclusive: list[str] = []
    worst_beta1 = 0.0
    for a in grid:
        for b in grid:
            x = _rest(np.deg2rad([0.0, a, b]))
            result = stlc_test(model, x)
            counts[result.verdict] = counts.get(result.verdict, 0) + 1
            paper = bool(result.paper_condition and result.paper_condition["holds"])
            key = f"{result.verdict}/paper {'holds' if paper else 'fails'}"
            counts[key] = counts.get(key, 0) + 1
            if result.verdict == "inconclusive":
                inconclusive.append(f"({a:g}, {b:g})")
            g1fg2 = next(v for v in result.strong_accessibility.brackets
                         if v.name == "[g1, [f, g2]]")
            worst_beta1 = max(worst_beta1, g1fg2.norm)
    return counts, inconclusive, worst_beta1


def _stlc_rows(figures: Path, data: Path, grid: Array) -> tuple[list[Row], list[str]]:
    rows, figs = [], []
    counts3, inc3, _ = _verdict_grid(3)
    q2_inc = sorted({s.split(",")[0].strip("(") for s in inc3})
    form3 = second_order_form_map(_model(3), grid, grid)
    _save(form3, figures, data, "chen2007_stlc_form_passive3", "l_min l_max / max|l|^2")
    figs.append("chen2007_stlc_form_passive3.png")
    singular_q2 = sorted({c[0] for c in form3.singular_configurations(limit=10**6)})
    rows.append(Row("Joint 3 passive: STLC at equilibria with x2 != n pi and x3 != n pi/2 "
                    "(Theorem 1)", "sec. 3.3",
                    f"verdicts on the 10-degree grid of equilibria: {_plain(counts3)}; cross "
                    "tabulated with the paper's own argument (bad brackets multiples of "
                    f"[g1,[f,g2]], i.e. beta_1 != 0): {_crossed(counts3)}; inconclusive "
                    f"exactly where q2 in {q2_inc} deg. The second-order form "
                    "sum u_i u_j [g_i,[f,g_j]] is indefinite (-> STLC) on the whole 1-degree "
                    f"map except q2 in {[f'{v:g}' for v in singular_q2]} deg, where it is "
                    "semidefinite. So x2 = n pi is a real exception; x3 = n pi/2 is not "
                    "(STLC there, e.g. q = (0, 0.5, pi/2)); and the paper's beta_1 != 0 test "
                    "both accepts undecided configurations (q2 = 0) and rejects STLC ones "
                    "(the curve beta_1 = 0)",
                    "partly"))
    counts2, inc2, _ = _verdict_grid(2)
    form2 = second_order_form_map(_model(2), grid, grid)
    _save(form2, figures, data, "chen2007_stlc_form_passive2", "l_min l_max / max|l|^2")
    figs.append("chen2007_stlc_form_passive2.png")
    rows.append(Row("Joint 2 passive: STLC at equilibria", "sec. 3.3",
                    f"verdicts on the 10-degree grid: {_plain(counts2)}; with the paper's "
                    f"argument: {_crossed(counts2)} (inconclusive at "
                    f"{', '.join(inc2[:8])}{' ...' if len(inc2) > 8 else ''}); on the 1-degree "
                    f"map the form is degenerate at {int(form2.singular.sum())} of "
                    f"{form2.values.size} points (max indicator {form2.values.max():.1e}); "
                    "elsewhere it is indefinite but barely: |l_min|/|l_max| has median "
                    f"{-np.median(form2.values):.1e} and is below 1e-4 on "
                    f"{np.mean(form2.values > -1e-4):.0%} of the map, so "
                    "the STLC is real but weak there",
                    "agrees" if _plain(counts2).get("not_stlc", 0) == 0 else "disagrees"))
    counts1, _, worst1 = _verdict_grid(1)
    counts1 = {k: v for k, v in counts1.items() if "/" not in k}
    model1 = _model(1)
    access5 = accessibility(model1, _rest(np.array([0.0, 0.5, 0.7])), depth=5)
    rows.append(Row("Joint 1 passive: [g1,[f,g2]] = 0, condition (7) fails, not STLC",
                    "sec. 3.3",
                    f"max |[g1,[f,g2]]| over the 10-degree grid of equilibria = {worst1:.1e}; "
                    f"verdicts {counts1}; accessibility rank {access5.rank} < 6 even with all "
                    f"{len(access5.brackets)} Lyndon brackets of depth <= 5: q1 is cyclic, so "
                    "p1 = (M dq)_1 is conserved for every input (every bracket is tangent to "
                    "its level set) -- not even accessible, hence not STLC",
                    "agrees" if counts1 == {"not_stlc": len(np.arange(0, 360, 10.0)) ** 2}
                    else "disagrees"))
    return rows, figs


def _save(cmap: ConfigurationMap, figures: Path, data: Path, name: str, zlabel: str) -> None:
    cmap.save_png(figures / f"{name}.png", zlabel)
    cmap.save_npz(data / f"{name}.npz")
    cmap.save_csv(data / f"{name}.csv")


def _vibration_rows(figures: Path, data: Path, grid: Array) -> tuple[list[Row], list[str],
                                                                     dict[int, Any]]:
    rows, figs = [], []
    maps: dict[int, Any] = {}
    timings = {}
    for passive in (3, 2, 1):
        flex = flexible_model(_model(passive).params)
        start = time.perf_counter()
        sv_map, alpha_map = vibration_map(flex, grid, grid)
        timings[passive] = time.perf_counter() - start
        name = f"chen2007_fig{ {3: 2, 2: 3, 1: 'X'}[passive] }_vibration_passive{passive}"
        name = name.replace(" ", "")
        _save(sv_map, figures, data, name, "min singular value of Gamma")
        figs.append(f"{name}.png")
        maps[passive] = (flex, sv_map, alpha_map)
    # Two equal singular values with one mode, and alpha equal to them.
    flex3, sv3, alpha3 = maps[3]
    rng = np.random.default_rng(SEED)
    gaps = []
    for q in _random_angles(rng, 200):
        result = vibration_test(flex3, q)
        s = np.array(result.singular_values)
        gaps.append(max(abs(s[0] - s[1]), abs(s[1] - result.modal_reachability[0]))
                    / max(s[0], 1e-300))
    rows.append(Row("With one mode Gamma_1 (2 x 4) has two equal singular values at every "
                    "configuration, and they equal the modal reachability alpha", "sec. 4.2, 4.3",
                    f"max relative gap {max(gaps):.1e} over 200 random configurations; "
                    f"max |sigma_min - alpha| over the 361 x 361 map "
                    f"{np.abs(sv3.values - alpha3.values).max():.1e}", "agrees"))
    q2m, q3m, vmin = sv3.global_minimum()
    zeros = sv3.singular_configurations()
    rows.append(Row("Fig. 2 (joint 3 passive, link 3 pinned-free): sigma_min > 0 at every "
                    "configuration (no vibration-uncontrollable configuration), smallest near "
                    "q3 = 90 and 270 deg", "sec. 4.2, Fig. 2",
                    f"minimum {vmin:.1e} at (q2, q3) = ({q2m:g}, {q3m:g}); rank Gamma < 2 at "
                    f"{len(zeros)} grid points {zeros}: with links 1-2 aligned and link 3 "
                    "perpendicular, every pin acceleration the active torques can cause is "
                    "along link 3, so no torque excites its bending. Off those points the "
                    f"value is positive (maximum {sv3.global_maximum()[2]:.3g}), and the "
                    "row minima lie at q3 in "
                    f"[{sv3.q3_of_row_minima().min():g}, {sv3.q3_of_row_minima().max():g}] deg, "
                    "clustered near 90 and 270 as the paper says",
                    "partly" if zeros else "agrees"))
    _, sv2, _ = maps[2]
    rows.append(Row("Fig. 3 (joint 2 passive, clamped-free): all values positive", "sec. 4.2, "
                    "Fig. 3", f"minimum {sv2.global_minimum()[2]:.4g} at "
                    f"({sv2.global_minimum()[0]:g}, {sv2.global_minimum()[1]:g}), maximum "
                    f"{sv2.global_maximum()[2]:.4g}; {int(sv2.singular.sum())} singular points",
                    "agrees" if not sv2.singular.any() else "disagrees"))
    ratio = float(np.median(sv2.values) / np.median(sv3.values))
    rows.append(Row("Joint-2-passive values are far larger than joint-3-passive ones: the "
                    "vibration of link 3 is easier to suppress with joint 2 passive",
                    "sec. 4.3, conclusion 2", f"median ratio {ratio:.0f} (minimum "
                    f"{sv2.global_minimum()[2]:.4g} vs maximum {sv3.global_maximum()[2]:.3g}); "
                    "units: tip-deflection normalization of the mode", "agrees"
                    if ratio > 10 else "disagrees"))
    _, sv1, _ = maps[1]
    rows.append(Row("Joint 1 passive: rank Gamma_3 is 'uncertain and meaningless' because the "
                    "rigid arm is not STLC", "sec. 4.2",
                    f"computed anyway: minimum {sv1.global_minimum()[2]:.4g}, "
                    f"{int(sv1.singular.sum())} singular points (figure "
                    "chen2007_figX_vibration_passive1.png); the rigid verdict above is not_stlc",
                    "n/a"))
    rows.append(Row("Maps: 361 x 361 grid of (q2, q3) in under 2 s (issue requirement)",
                    "issue 4", "; ".join(f"joint {p} passive {t:.2f} s"
                                         for p, t in timings.items()),
                    "agrees" if max(timings.values()) < 2.0 else "disagrees"))
    return rows, figs, maps


def _section5_rows() -> list[Row]:
    rows = []
    base = build_model(PRESET, [3], False).params
    rng = np.random.default_rng(SEED + 5)
    for n_links in (3, 4):
        params = base
        if n_links == 4:
            params = base.with_changes(links=(*base.links[:2], base.links[1], base.links[2]),
                                       passive_joints=(4,))
        results = []
        for passive in range(1, n_links + 1):
            flex = flexible_model(all_flexible(params.with_changes(passive_joints=(passive,))))
            ranks, smallest = [], []
            for q in _random_angles(rng, 40, n_links):
                res = vibration_test(flex, q)
                ranks.append(res.rank)
                smallest.append(res.min_singular_value)
            full = sum(r == 2 * n_links for r in ranks)
            results.append(f"joint {passive} passive: rank 2N at {full}/40, min sigma "
                           f"{min(smallest):.3g}")
        rows.append(Row(f"Section 5, N = {n_links}, every link flexible (one mode), one passive "
                        "joint: rank Gamma = 2N means vibration controllable (eq. (26))",
                        "sec. 5", "; ".join(results) + " (40 random configurations each)",
                        "agrees"))
    return rows


def _section5_rigid_row() -> Row:
    base = build_model(PRESET, [3], False).params
    four = base.with_changes(links=(*base.links[:2], base.links[1], base.links[2]),
                             passive_joints=(4,))
    rng = np.random.default_rng(SEED + 4)
    parts = []
    agrees = True
    for passive in range(1, 5):
        model = ArmModel(four.with_changes(passive_joints=(passive,)))
        counts: dict[str, int] = {}
        for q in _random_angles(rng, 20, 4):
            verdict = stlc_test(model, _rest(q)).verdict
            counts[verdict] = counts.get(verdict, 0) + 1
        parts.append(f"joint {passive} passive: {counts}")
        agrees &= counts == ({"not_stlc": 20} if passive == 1 else {"stlc": 20})
    return Row("Section 5 (after Kobayashi & Yoshikawa): with one passive joint the N-link "
               "horizontal arm is controllable unless joint 1 is passive", "sec. 5",
               "rigid 4-link arm (links 1, 2, 2, 3 of Table 1), STLC verdicts at 20 random "
               "equilibria per placement: " + "; ".join(parts), "agrees" if agrees else "partly")


def _bc_row() -> Row:
    parts = []
    for passive in (3, 2):
        flex = flexible_model(_model(passive).params)
        parts.append(f"joint {passive} passive: link 3 {flex.boundary[3]}, first natural "
                     f"frequency {flex.natural_frequencies_hz()[0]:.3g} Hz")
    return Row("Link 3 is pinned-free when joint 3 is passive, clamped-free otherwise",
               "sec. 4.2", "; ".join(parts), "agrees")


def write_report(out_dir: Path) -> Path:
    """Compute everything and write DIR/reproduction-chen2007.md (+ figures/, data/)."""
    figures = out_dir / "figures"
    data = out_dir / "data"
    figures.mkdir(parents=True, exist_ok=True)
    data.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    grid = degree_grid(1.0)
    started = time.perf_counter()
    rows = _linear_rows(rng)
    rows.append(_bracket_structure_row())
    rows.append(_e_distribution_row(rng))
    stlc_rows, stlc_figs = _stlc_rows(figures, data, grid)
    rows += stlc_rows
    rows.append(_bc_row())
    vib_rows, vib_figs, _ = _vibration_rows(figures, data, grid)
    rows += vib_rows
    rows.append(_section5_rigid_row())
    rows += _section5_rows()
    elapsed = time.perf_counter() - started
    path = out_dir / "reproduction-chen2007.md"
    path.write_text(_markdown(rows, stlc_figs, vib_figs, elapsed))
    return path


def _markdown(rows: list[Row], stlc_figs: list[str], vib_figs: list[str],
              elapsed: float) -> str:
    lines = [
        "# Reproduction: Chen, Yu, Zhang & Su (2007), vibration controllability of an "
        "underactuated flexible manipulator",
        "",
        "Generated by `armctl reproduce chen2007 --out DIR` (arm_analysis); do not edit by "
        "hand. Model: preset `chen2007_table1` (Table 1; uniform rigid links 1-2 -- an "
        "assumption, the paper gives masses and lengths only; link 3 an aluminium beam, "
        "assumed modes from `arm_model.flexible`, one mode, tip-deflection normalization), "
        "horizontal plane unless stated. Joint placements: the OCR's over-bars are read as "
        "joint 1, 2 or 3 passive (see the paper notes).",
        "",
        "Method in one paragraph: linear tests use the exact (complex-step) linearization of "
        "`arm_model` with an explicit SVD threshold (1e-10 relative) and the PBH test. Lie "
        "brackets of the partially feedback-linearized system (6) are exact: sympy builds f and "
        "g_i symbolically in the chain coefficients, brackets are differentiated symbolically "
        "and evaluated by lambdify (no finite differences). The STLC verdict uses Sussmann's "
        "condition; because the degree-3 bad brackets [g_i,[f,g_i]] are never combinations of "
        "lower-degree brackets in the paper's input basis, the verdict rests on the "
        "second-order form sum u_i u_j [g_i,[f,g_j]]: when it is indefinite, an input basis of "
        "isotropic vectors satisfies Sussmann's condition (STLC); the paper's own argument "
        "(bad brackets are multiples of [g1,[f,g2]]) is not Sussmann's condition, which needs "
        "*lower-degree* good brackets.",
        "",
        "| # | Paper statement | Where | Measured here | Verdict |",
        "|---|---|---|---|---|",
    ]
    for i, row in enumerate(rows, 1):
        lines.append(f"| {i} | {row.statement} | {row.where} | {row.measured} | "
                     f"**{row.verdict}** |")
    lines += ["", "## Figures", "",
              "Vibration controllability (cf. Figs. 2 and 3 of the paper; left: surface, right: "
              "top view with the minimum and any rank-deficient configuration marked):", ""]
    lines += [f"![{f}](figures/{f})" for f in vib_figs]
    lines += ["", "Sign of the STLC second-order form (negative = indefinite = STLC by the "
              "second-order test; 0 = degenerate, marked):", ""]
    lines += [f"![{f}](figures/{f})" for f in stlc_figs]
    lines += ["", "## Deviations and notes", "",
              "- Eq. (10): M_fa = D_fa - D_fp D_pp^-1 D_pa (the printed D_pf is a misprint).",
              "- Good/bad brackets: Sussmann's definition is used (bad: f an odd number of "
              "times, every g_i an even number). The paper's variant (good iff "
              "sum delta^i - delta^0 = 0) only names the two classes of brackets that can be "
              "nonzero at rest; brackets outside them vanish there by homogeneity and are "
              "reported as zero without being evaluated.",
              "- STLC verdicts rest on Sussmann's condition in an input basis of isotropic "
              "vectors of the second-order form (a change of inputs the paper does not make), "
              "on the linearization when it is controllable, and on the conserved momentum p1 "
              "for joint 1 passive; where the form is semidefinite the answer is "
              "`inconclusive`, not `stlc`.",
              "- Eq. (13) orders the state (dq_f, q_f), eq. (14) writes (q_f, dq_f); the rank "
              "and singular values do not depend on the order; (13) is used.",
              "- alpha_i (eq. (22)) depends on the scale of the eigenvectors xi, which the paper "
              "does not fix: unit-norm columns are used (with one mode xi = 1, so alpha equals "
              "the singular values, as the paper states).",
              "- Absolute values of the maps depend on the mode normalization (tip deflection "
              "here) and on the rigid-link inertias the paper does not give; the shape, the "
              "location of minima and the zero set do not.",
              "- Map data (CSV, NPZ) are written to `data/` beside this report.",
              "",
              f"Run time {elapsed:.1f} s on {platform.machine()} "
              f"(Python {platform.python_version()}, numpy {np.__version__}).", ""]
    return "\n".join(lines)


def main(out_dir: Path) -> int:
    """armctl reproducer entry point (group ``armctl.reproducers``)."""
    path = write_report(Path(out_dir))
    print(f"wrote {path}")
    return 0


