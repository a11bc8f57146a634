"""Progress bars in a log (issue 21 item 11): plain lines, not one line of redraws."""

from __future__ import annotations

import io
import time

from arm_controller.progress import progress_bar


def test_a_bar_not_on_a_terminal_writes_whole_short_lines() -> None:
    log = io.StringIO()                   # not a terminal, like a node's log or a pipe
    with progress_bar(total=200, desc="planning", unit="step", file=log,
                      interval_s=0.05) as bar:
        for _ in range(200):
            time.sleep(0.002)
            bar.update(1)
    text = log.getvalue()
    lines = text.splitlines()
    assert "\r" not in text and text.endswith("\n")
    assert 2 <= len(lines) <= 40, lines          # periodic, not one per update
    assert all(len(line) <= 100 for line in lines), max(map(len, lines))
    assert lines[-1].startswith("planning: 100%") and "200/200" in lines[-1], lines[-1]


def test_a_disabled_bar_writes_nothing() -> None:
    log = io.StringIO()
    with progress_bar(total=3, file=log, disable=True) as bar:
        bar.update(3)
    assert log.getvalue() == ""
