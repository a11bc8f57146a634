"""Robustness benchmark and leaderboard (issue 13), after dfki's double_pendulum benchmark.

:mod:`.categories` (the six categories and their axes), :mod:`.metrics` (the leaderboard
metric functions and RealAI score v2), :mod:`.robustness` (runs, scores, report),
:mod:`.leaderboard` (all registered controllers). CLI: :mod:`arm_experiments.benchmark_cli`.
"""

from .categories import CATEGORIES, BenchmarkSpec, Case, all_cases, category_fraction
from .robustness import X0, RobustnessResult, run_robustness, write_outputs

__all__ = ["CATEGORIES", "X0", "BenchmarkSpec", "Case", "RobustnessResult", "all_cases",
           "category_fraction", "run_robustness", "write_outputs"]
