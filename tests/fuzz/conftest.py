"""Fuzz profiles and the per-interface counts table (printed at the end of every session).

``ARM_FUZZ_PROFILE`` unset: the short profile (a few hundred inputs per interface, part of
``make test``); ``ARM_FUZZ_PROFILE=full``: >= 10 000 per interface (``make fuzz``). The
hypothesis profiles are registered here; each test takes its count from
``tests.fuzz.fuzzlib.fuzz_settings`` (so loading a profile does not change other tests).
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, settings

from tests.fuzz.fuzzlib import COUNTS, FULL_EXAMPLES, PROFILE

settings.register_profile("arm_fuzz_short", max_examples=200, deadline=None, database=None,
                          suppress_health_check=list(HealthCheck))
settings.register_profile("arm_fuzz_full", max_examples=FULL_EXAMPLES, deadline=None,
                          database=None, suppress_health_check=list(HealthCheck))


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config
                            ) -> None:
    if not COUNTS:
        return
    write = terminalreporter.write_line
    terminalreporter.section(f"fuzz counts (profile {PROFILE})")
    width = max(len("interface"), *map(len, COUNTS))
    header = f"{'interface':<{width}} {'tried':>8} {'errors':>8} {'crashes':>8} {'hangs':>6} " \
             f"{'non-finite':>10}"
    write(header)
    write("-" * len(header))
    for name, c in sorted(COUNTS.items()):
        write(f"{name:<{width}} {c.tried:>8} {c.errors:>8} {c.crashes:>8} {c.hangs:>6} "
              f"{c.nonfinite:>10}")
