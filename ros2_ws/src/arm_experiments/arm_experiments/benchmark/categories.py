"""The six robustness categories of the benchmark and their swept axes.

After dfki's double_pendulum benchmark (``analysis/benchmark.py``, leaderboard
``robustness_v2``), adapted to this 3-link arm (see docs/benchmark.md for the differences):

==================  =====================================================================
category            axis (``steps`` values each; 21 by default)
==================  =====================================================================
``model``           every mass, length, com and inertia of the 3 links times 0.75..1.25
                    (one parameter at a time, 12 axes), plus the joint damping b_j in
                    [0, damping_max] and Coulomb friction f_cj in [0, coulomb_max] per joint
                    (6 axes): one run per value
``velocity_noise``  Gaussian noise on the measured joint rates, sigma 0..0.5 rad/s,
                    ``noise_repetitions`` seeds per value
``torque_noise``    Gaussian noise on the active torques, sigma 0..1.1 N m, repetitions
``motor_lag``       u_k = u_{k-1} + k (u_cmd - u_{k-1}), k 0.1..2.0
``delay``           the command reaches the motors 0..40 ms late (whole control steps)
``perturbation``    ``perturbations`` seeded runs, each with ``pulses_per_joint`` Gaussian
                    torque pulses on every joint (the passive one too)
==================  =====================================================================

Scoring (as double_pendulum's ``benchmark_scores``): a category's success fraction is the
fraction of its runs that succeed, except for the two noise categories, where a swept value
counts as a success when more than half of its repetitions succeed and the fraction is over
the values. The overall score is the mean of the six fractions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from arm_model import ArmModel

from ..episode import EpisodeError, PlantOptions

CATEGORIES = ("model", "velocity_noise", "torque_noise", "motor_lag", "delay", "perturbation")
LINK_FIELDS = ("mass", "length", "com", "inertia")


@dataclass(frozen=True)
class BenchmarkSpec:
    """Axes, run length and seeds of one robustness benchmark (defaults: the full one)."""

    steps: int = 21                         # values per swept axis
    model_range: float = 0.25               # +- fraction of each link parameter
    damping_max: float = 0.5                # N m s/rad
    coulomb_max: float = 1.0                # N m
    coulomb_epsilon: float = 0.05           # rad/s (tanh regularization, episode docstring)
    velocity_noise_max: float = 0.5         # rad/s
    torque_noise_max: float = 1.1           # N m
    lag_min: float = 0.1
    lag_max: float = 2.0
    delay_max: float = 0.040                # s
    noise_repetitions: int = 5
    perturbations: int = 50
    pulses_per_joint: int = 3
    pulse_min_gap: float = 1.0              # s between the pulses of one joint
    pulse_sigma: tuple[float, float] = (0.01, 0.05)     # s
    pulse_amplitude: tuple[float, float] = (0.5, 5.0)   # N m (random sign)
    duration: float = 25.0                  # s per run
    hold: float = 2.0                       # s: balanced for the last hold seconds
    seed: int = 0

    @classmethod
    def quick(cls) -> BenchmarkSpec:
        """A small version for smoke tests: 3 values per axis, 1 repetition, 3 perturbation
        runs, 12 s runs (the torque_limited swing-up ends at about 9 s)."""
        return cls(steps=3, noise_repetitions=1, perturbations=3, duration=12.0)

    def validate(self) -> None:
        checks = [
            ("steps", self.steps, 2 <= self.steps <= 1001, "an integer in [2, 1001]"),
            ("noise_repetitions", self.noise_repetitions, 1 <= self.noise_repetitions <= 1000,
             "an integer in [1, 1000]"),
            ("perturbations", self.perturbations, 1 <= self.perturbations <= 10000,
             "an integer in [1, 10000]"),
            ("pulses_per_joint", self.pulses_per_joint, 0 <= self.pulses_per_joint <= 20,
             "an integer in [0, 20]"),
            ("model_range", self.model_range, 0 < self.model_range < 1, "in (0, 1)"),
            ("duration", self.duration, math.isfinite(self.duration) and self.duration > 0,
             "finite and > 0 s"),
            ("hold", self.hold, 0 <= self.hold < self.duration, "in [0, duration) s"),
            ("lag_min", self.lag_min, 0 < self.lag_min <= self.lag_max <= 2,
             "0 < lag_min <= lag_max <= 2"),
        ]
        for name, value, ok, allowed in checks:
            if not ok:
                raise EpisodeError(f"benchmark {name} must be {allowed} (got {value!r})")
        for name in ("damping_max", "coulomb_max", "velocity_noise_max", "torque_noise_max",
                     "delay_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise EpisodeError(f"benchmark {name} must be finite and >= 0 (got {value})")


@dataclass(frozen=True)
class Case:
    """One run of the benchmark: which category and axis, the swept value, and its plant."""

    category: str
    axis: str
    value: float
    repetition: int
    plant: PlantOptions


def _linspace(lo: float, hi: float, steps: int) -> list[float]:
    return [float(v) for v in np.linspace(lo, hi, steps)]


def model_cases(model: ArmModel, base: PlantOptions, spec: BenchmarkSpec) -> list[Case]:
    cases = []
    factors = _linspace(1 - spec.model_range, 1 + spec.model_range, spec.steps)
    for index, link in enumerate(model.params.links, start=1):
        for name in LINK_FIELDS:
            key = f"links.{index}.{name}"
            nominal = float(getattr(link, name))
            for factor in factors:
                plant = replace(base, settings=(*base.settings, (key, nominal * factor)))
                cases.append(Case("model", key, factor, 0, plant))
    n = model.n
    for field, top in (("damping", spec.damping_max), ("coulomb", spec.coulomb_max)):
        for joint in range(n):
            for value in _linspace(0.0, top, spec.steps):
                vector = [0.0] * n
                vector[joint] = value
                vec = tuple(vector)
                plant = (replace(base, damping=vec) if field == "damping" else
                         replace(base, coulomb=vec, coulomb_epsilon=spec.coulomb_epsilon))
                cases.append(Case("model", f"{field}.{joint + 1}", value, 0, plant))
    return cases


def _seed(spec: BenchmarkSpec, *parts: int) -> int:
    """A per-run seed derived from the benchmark seed (stable across versions of numpy)."""
    return int(np.random.SeedSequence([spec.seed, *parts]).generate_state(1)[0])


def noise_cases(base: PlantOptions, spec: BenchmarkSpec) -> list[Case]:
    cases = []
    for i, sigma in enumerate(_linspace(0.0, spec.velocity_noise_max, spec.steps)):
        for rep in range(spec.noise_repetitions):
            plant = replace(base, noise_velocity=sigma, seed=_seed(spec, 1, i, rep))
            cases.append(Case("velocity_noise", "sigma", sigma, rep, plant))
    for i, sigma in enumerate(_linspace(0.0, spec.torque_noise_max, spec.steps)):
        for rep in range(spec.noise_repetitions):
            plant = replace(base, torque_noise=sigma, seed=_seed(spec, 2, i, rep))
            cases.append(Case("torque_noise", "sigma", sigma, rep, plant))
    return cases


def lag_cases(base: PlantOptions, spec: BenchmarkSpec) -> list[Case]:
    return [Case("motor_lag", "k", k, 0, replace(base, motor_lag=k))
            for k in _linspace(spec.lag_min, spec.lag_max, spec.steps)]


def delay_cases(base: PlantOptions, spec: BenchmarkSpec, control_dt: float) -> list[Case]:
    """Delays in whole control steps: the swept value is the delay actually applied (s)."""
    cases = []
    for delay in _linspace(0.0, spec.delay_max, spec.steps):
        steps = round(delay / control_dt)
        cases.append(Case("delay", "seconds", steps * control_dt, 0,
                          replace(base, delay_steps=steps)))
    return cases


def pulses(spec: BenchmarkSpec, run: int, n: int) -> tuple[tuple[int, float, float, float], ...]:
    """The torque pulses of perturbation run ``run``: per joint ``pulses_per_joint`` centres
    uniform in [a, duration - a] (a = 1 s, or a tenth of a shorter run) and at least
    ``pulse_min_gap`` apart (redrawn until they are), widths and amplitudes uniform in their
    ranges, random signs."""
    rng = np.random.default_rng([spec.seed, 3, run])
    out: list[tuple[int, float, float, float]] = []
    lo = min(1.0, 0.1 * spec.duration)
    hi = spec.duration - lo
    count = spec.pulses_per_joint
    for joint in range(1, n + 1):
        for _ in range(1000):
            centres = np.sort(rng.uniform(lo, hi, count))
            if count < 2 or np.min(np.diff(centres)) >= spec.pulse_min_gap:
                break
        else:
            raise EpisodeError(f"benchmark pulse_min_gap {spec.pulse_min_gap} s leaves no "
                               f"room for {count} pulses in {spec.duration} s")
        sigmas = rng.uniform(*spec.pulse_sigma, count)
        amplitudes = rng.uniform(*spec.pulse_amplitude, count) * rng.choice([-1.0, 1.0], count)
        out.extend((joint, float(c), float(s), float(a))
                   for c, s, a in zip(centres, sigmas, amplitudes, strict=True))
    return tuple(out)


def perturbation_cases(model: ArmModel, base: PlantOptions, spec: BenchmarkSpec
                       ) -> list[Case]:
    return [Case("perturbation", "run", float(run), run,
                 replace(base, perturbations=pulses(spec, run, model.n)))
            for run in range(spec.perturbations)]


def all_cases(model: ArmModel, base: PlantOptions, spec: BenchmarkSpec, control_dt: float,
              categories: tuple[str, ...] = CATEGORIES) -> list[Case]:
    """Every run of the benchmark, in category order."""
    spec.validate()
    unknown = sorted(set(categories) - set(CATEGORIES))
    if unknown:
        raise EpisodeError(f"categories must be among {list(CATEGORIES)} (got {unknown})")
    cases: list[Case] = []
    if "model" in categories:
        cases += model_cases(model, base, spec)
    noisy = [c for c in noise_cases(base, spec) if c.category in categories]
    cases += [c for c in noisy if c.category == "velocity_noise"]
    cases += [c for c in noisy if c.category == "torque_noise"]
    if "motor_lag" in categories:
        cases += lag_cases(base, spec)
    if "delay" in categories:
        cases += delay_cases(base, spec, control_dt)
    if "perturbation" in categories:
        cases += perturbation_cases(model, base, spec)
    return cases


def category_fraction(category: str, values: list[float], successes: list[bool]) -> float:
    """Success fraction of one category (noise categories: a value succeeds when more than
    half of its repetitions do, as double_pendulum's ``benchmark_scores``)."""
    if not successes:
        return math.nan
    if category in ("velocity_noise", "torque_noise"):
        groups: dict[float, list[bool]] = {}
        for value, ok in zip(values, successes, strict=True):
            groups.setdefault(value, []).append(ok)
        return float(np.mean([np.mean(g) > 0.5 for g in groups.values()]))
    return float(np.mean(successes))
