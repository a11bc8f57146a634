"""``armctl analyze controllability|stlc|vibration|map``: the analysis core from the shell.

Every verb takes ``--preset`` (or ``--model`` for a YAML file), ``--passive`` (1-based),
``--gravity/--no-gravity`` (default: the model's own) and ``--q`` (joint angles in rad, or
angles and velocities; default: upright at rest). ``--json`` prints the Controllability.srv
response fields (the same dictionary the service node sends); non-finite numbers print as
null. Values may start with a minus (``--q -0.5,0.3,0.2``, ``--q=-0.5,0.3,0.2``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from .answer import ControllabilityReport, answer_query, dumps
from .errors import QueryError
from .stlc import DEFAULT_DEPTH


def _numbers(text: str) -> list[float]:
    """One --q word: a number or comma-separated numbers."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--q takes numbers (rad), got {text!r}") from None

def _common(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--preset", default="chen2007_table1",
                        help="model preset (default chen2007_table1)")
    source.add_argument("--model", dest="model_path", type=Path, help="model YAML file")
    parser.add_argument("--passive", type=int, nargs="+", metavar="J",
                        help="passive joints, 1-based (default: the model's own)")
    parser.add_argument("--gravity", action=argparse.BooleanOptionalAction, default=None,
                        help="gravity on/off (default: the model's own)")
    parser.add_argument("--q", type=_numbers, nargs="+", metavar="RAD",
                        help="N joint angles (rad), or N angles and N velocities; "
                        "space- or comma-separated (like episode's --x0)")
    parser.add_argument("--degrees", action="store_true", help="--q angles are in degrees")
    parser.add_argument("--rtol", type=float, default=1e-10,
                        help="relative singular-value threshold of rank decisions")
    parser.add_argument("--json", action="store_true",
                        help="print the Controllability.srv response fields as JSON")


def _query(args: argparse.Namespace, tests: list[str], **extra: Any) -> ControllabilityReport:
    source = str(args.model_path) if args.model_path is not None else args.preset
    q = None
    if args.q is not None:
        q = [value for group in args.q for value in group]
        if args.degrees:
            q = list(np.deg2rad(q))
    return answer_query(source, args.passive, args.gravity, q, tests, rtol=args.rtol, **extra)


def _emit(args: argparse.Namespace, report: ControllabilityReport, verbose: str = "") -> int:
    if args.json:
        fields = report.to_response_fields()
        print(dumps(fields, indent=2))
    else:
        print(f"model {report.model}, passive joints {list(report.passive_joints)}, "
              f"g = {report.gravity} m/s^2, x = {[round(v, 6) for v in report.state]}")
        print(report.summary())
        if verbose:
            print(verbose)
    return 0


def _bracket_table(report: ControllabilityReport) -> str:
    if report.stlc is None:
        return ""
    lines = ["brackets at x (Lyndon basis; kind per Sussmann; zero rows omitted):"]
    for b in report.stlc.accessibility.brackets:
        if b.norm > report.stlc.accessibility.tolerance:
            values = ", ".join(f"{v:.6g}" for v in b.value)
            lines.append(f"  {b.name:32s} {'bad ' if b.bad else 'good'} deg {b.degree}: "
                         f"({values})")
    second = report.stlc.second_order
    lines.append(f"second-order form [g_i,[f,g_j]] mod span{{g, [f,g]}}: "
                 f"{second.classification}, eigenvalues "
                 f"{[round(float(v), 6) for v in second.eigenvalues]}")
    strong = report.stlc.strong_accessibility
    lines.append(f"condition (7): dim span G_2..G_{strong.k_star} = {strong.dimension} "
                 f"(n - m = {strong.required}): {'holds' if strong.holds else 'fails'}")
    return "\n".join(lines)


def _run_controllability(args: argparse.Namespace) -> int:
    return _emit(args, _query(args, ["linear"]))


def _run_stlc(args: argparse.Namespace) -> int:
    if not 2 <= args.depth <= 6:
        raise QueryError(f"--depth must be in [2, 6] (got {args.depth})")
    report = _query(args, ["linear", "stlc"], depth=args.depth)
    return _emit(args, report, _bracket_table(report))


def _run_vibration(args: argparse.Namespace) -> int:
    report = _query(args, ["vibration"], all_links_flexible=args.all_flexible)
    return _emit(args, report)


def _run_map(args: argparse.Namespace) -> int:
    from .maps import degree_grid, second_order_form_map, vibration_map
    from .models import build_model
    from .vibration import flexible_model

    source = str(args.model_path) if args.model_path is not None else args.preset
    model = build_model(source, args.passive, args.gravity)
    grid = degree_grid(args.step)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{model.params.name}_passive{''.join(map(str, model.passive_joints))}"
    if args.all_flexible:
        stem += "_all_flexible"
    results: dict[str, Any] = {}
    if args.what in ("vibration", "both"):
        flex = flexible_model(model.params, args.all_flexible)
        sv_map, _ = vibration_map(flex, grid, grid, args.rtol)
        name = f"{stem}_vibration_min_sv"
        sv_map.save_npz(out / f"{name}.npz")
        sv_map.save_csv(out / f"{name}.csv")
        sv_map.save_png(out / f"{name}.png", "min singular value of Gamma")
        results["vibration"] = sv_map.summary()
    if args.what in ("form", "both"):
        form = second_order_form_map(model, grid, grid)
        name = f"{stem}_stlc_form"
        form.save_npz(out / f"{name}.npz")
        form.save_csv(out / f"{name}.csv")
        form.save_png(out / f"{name}.png", "l_min l_max / max|l|^2")
        results["stlc_form"] = form.summary()
    if args.json:
        print(dumps(results, indent=2))
    else:
        for key, summary in results.items():
            q2, q3, value = summary["global_minimum_q2_q3_value"]
            print(f"{key}: {summary['title']}: minimum {value:.6g} at q2={q2:g}, q3={q3:g} deg;"
                  f" {summary['singular_count']} singular grid points"
                  + (f", e.g. {summary['singular_configurations_q2_q3'][:6]}"
                     if summary["singular_count"] else ""))
            print(f"  local minima: {summary['local_minima_q2_q3_value'][:6]}")
        print(f"wrote {out}/{stem}_*.png|csv|npz")
    return 0


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """armctl entry point (group ``armctl.verbs``): adds ``analyze``."""
    parser = sub.add_parser("analyze", help="controllability analyses (Chen 2007)",
                            description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    lin = verbs.add_parser("controllability", help="Kalman rank, singular values, PBH")
    _common(lin)
    lin.set_defaults(func=_run_controllability)
    stlc = verbs.add_parser("stlc", help="Lie brackets, accessibility rank, STLC verdict")
    _common(stlc)
    stlc.add_argument("--depth", type=int, default=DEFAULT_DEPTH,
                      help=f"bracket length up to which to search (default {DEFAULT_DEPTH})")
    stlc.set_defaults(func=_run_stlc)
    vib = verbs.add_parser("vibration", help="vibration controllability matrix, alpha_i")
    _common(vib)
    vib.add_argument("--all-flexible", action="store_true",
                     help="Chen 2007 section 5: every link flexible, one mode each")
    vib.set_defaults(func=_run_vibration)
    maps = verbs.add_parser("map", help="maps over (q2, q3): PNG, CSV, NPZ")
    _common(maps)
    maps.add_argument("--what", choices=("vibration", "form", "both"), default="vibration",
                      help="vibration: min singular value of Gamma; form: STLC second-order "
                      "form indicator")
    maps.add_argument("--step", type=float, default=1.0, help="grid step in degrees")
    maps.add_argument("--all-flexible", action="store_true",
                      help="Chen 2007 section 5: every link flexible, one mode each")
    maps.add_argument("--out", type=Path, default=Path("out/analysis"), help="output directory")
    maps.set_defaults(func=_run_map)
