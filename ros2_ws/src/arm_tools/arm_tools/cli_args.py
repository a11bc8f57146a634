"""Argument words that start with a minus and a digit are values: ``--x0 -0.84,0.73,0``.

argparse decides whether a word is an option or a value before any option sees it, with its
negative-number pattern, which in Python 3.11 / 3.12 accepts only a single plain number
(``-0.84``, not ``-0.84,0.73`` or ``-1e-3``): ``--x0 -0.84,0.73`` then fails with "expected one
argument". :func:`accept_negative_values` widens that pattern (Python 3.13's own rule: a minus
followed by a digit, plus ``-inf``/``-nan``); ``armctl`` applies it to every verb's parser
(:func:`accept_negative_values_everywhere`), so every vector option of every verb takes a
negative first value in both spellings, ``--x0 -0.84,...`` and ``--x0=-0.84,...``.
"""

from __future__ import annotations

import argparse
import re

#: A word that starts with a minus followed by a digit, ".digit", "inf" or "nan" is a value (a
#: number or the first of comma-separated numbers), never an option.
NEGATIVE_VALUE = re.compile(r"^-(?:\.?\d|inf|nan)", re.IGNORECASE)


def accept_negative_values(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` read ``-0.84,0.73,...``, ``-1e-3`` and ``-inf`` as option values."""
    clashes = [o for o in parser._option_string_actions if NEGATIVE_VALUE.match(o)]
    if clashes:
        raise ValueError(f"accept_negative_values: {parser.prog} has options spelled like "
                         f"negative numbers: {clashes}")
    parser._negative_number_matcher = NEGATIVE_VALUE
    return parser


def accept_negative_values_everywhere(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """:func:`accept_negative_values` on ``parser`` and each of its sub-parsers, recursively.

    A parser that has an option spelled like a negative number (``topic pub -1``, ros2's
    ``--once``) keeps argparse's rule: there ``-1`` must stay that option.
    """
    if not any(NEGATIVE_VALUE.match(o) for o in parser._option_string_actions):
        accept_negative_values(parser)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                accept_negative_values_everywhere(sub)
    return parser
