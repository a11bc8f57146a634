"""Progress bars that stay readable in a log: tqdm on a terminal, plain lines otherwise.

tqdm redraws its bar with carriage returns; written to a file or a pipe (a node's log, CI)
that is one line growing by every redraw (10 kB seen for one plan). :func:`progress_bar` gives
tqdm on a terminal and, anywhere else, the same bar as one complete line every
``PLAIN_INTERVAL_S`` seconds (and at the end)::

    with progress_bar(total=n, desc="sweep", unit="step") as bar:
        bar.update(1)
"""

from __future__ import annotations

import sys
from typing import IO, Any

from tqdm import tqdm

PLAIN_INTERVAL_S = 10.0     # a plain line at most this often
PLAIN_COLUMNS = 100


class LineStream:
    """A text stream for tqdm that turns each redraw (``\\r`` + bar) into a whole line."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        for part in text.split("\r"):
            line = part.strip()
            if line:
                self.stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def progress_bar(*, file: IO[str] | None = None, disable: bool = False,
                 interval_s: float = PLAIN_INTERVAL_S, **kwargs: Any) -> tqdm[Any]:
    """``tqdm(**kwargs)`` on stderr (or ``file``); plain lines when that is not a terminal."""
    stream = sys.stderr if file is None else file
    if _is_terminal(stream):
        return tqdm(file=stream, disable=disable, **kwargs)
    kwargs.pop("mininterval", None)      # a terminal's redraw rate: not for a log
    return tqdm(file=LineStream(stream), disable=disable, mininterval=interval_s,
                maxinterval=max(interval_s, 10.0), ncols=PLAIN_COLUMNS, ascii=True,
                dynamic_ncols=False, **kwargs)
