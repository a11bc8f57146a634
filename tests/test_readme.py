"""The README as a user reads it (issue 21 items 2 and 10).

* The set-up line: the README's own ``source ...env.sh`` line, taken from README.md, in a fresh
  ``bash`` with a clean environment (``env -i``): then ``armctl run arm_sim sim_node`` starts
  and stops cleanly, ``arm_interfaces`` imports, ``armctl --help`` works and discovery is
  LOCALHOST.
* The README's command blocks: every ``armctl`` verb and option shown in a ```sh block is in
  that verb's ``--help`` (read from ``--help``, so verbs added later are checked too).
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
from functools import cache
from pathlib import Path

import pytest
from arm_tools.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def sh_blocks(text: str) -> list[list[str]]:
    """The lines of every ```sh block, with backslash continuations joined."""
    blocks = []
    for body in re.findall(r"^```sh\n(.*?)^```", text, flags=re.S | re.M):
        joined = re.sub(r"\\\n\s*", " ", body)
        blocks.append([line.rstrip() for line in joined.splitlines() if line.strip()])
    return blocks


def setup_line() -> str:
    """The README's set-up line: ``source ...env.sh`` alone (with a comment); other lines
    that start with it (the two-terminal recipe) must source the same file."""
    sourcing = [line for block in sh_blocks(README.read_text()) for line in block
                if re.match(r"^source \S*env\.sh\b", line)]
    lines = [line for line in sourcing if re.match(r"^source \S*env\.sh\s*(#.*)?$", line)]
    assert len(lines) == 1, f"the README shows {len(lines)} set-up lines: {lines}"
    command = lines[0].split("#")[0].strip()
    assert all(line.startswith(command + " ") for line in sourcing), sourcing
    return lines[0]


@pytest.mark.ros
def test_the_readme_setup_line_works_in_a_fresh_shell(ros_env: dict[str, str]) -> None:
    script = "\n".join([
        "set -e",
        setup_line(),
        'echo "discovery=$ROS_AUTOMATIC_DISCOVERY_RANGE"',
        'python -c "from arm_interfaces.srv import Controllability; print(\'imported\')"',
        "armctl --help > /dev/null && echo help-ok",
        # briefly: until SIGINT after 8 s, which the node answers with its statistics line
        "timeout --preserve-status -s INT 8 armctl run arm_sim sim_node",
        'echo "sim exit $?"',
    ])
    clean = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin",
             "ROS_DOMAIN_ID": ros_env["ROS_DOMAIN_ID"]}
    result = subprocess.run(["env", "-i", *[f"{k}={v}" for k, v in clean.items()],
                             "bash", "--noprofile", "--norc", "-c", script],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    text = result.stdout + result.stderr
    assert result.returncode == 0, text
    assert "discovery=LOCALHOST" in text and "imported" in text and "help-ok" in text, text
    assert "lai2011_table1: 3 joints" in text and " steps (" in text, text   # ran, then stopped
    assert "sim exit 0" in text and "not found" not in text, text


@cache
def _armctl_parser() -> argparse.ArgumentParser:
    return build_parser()      # every installed verb, as `armctl --help` lists them


def _verb_parser(words: list[str]) -> tuple[list[str], argparse.ArgumentParser]:
    """The longest verb path at the start of ``words`` (``bag info``) and its parser: what
    ``armctl bag info --help`` prints is that parser's help."""
    parser, path = _armctl_parser(), []
    for word in words:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            break
        parser = subs[0].choices[word]
        path.append(word)
    return path, parser


def readme_armctl_commands() -> list[list[str]]:
    """Each ``armctl ...`` command of the README's ```sh blocks as words, placeholders'
    brackets and alternatives (``[--hold S]``, ``a|b``) opened up, comments dropped."""
    commands = []
    for block in sh_blocks(README.read_text()):
        for line in block:
            text = re.sub(r"[\[\]|]", " ", line.split("  #")[0].split(" # ")[0])
            lexer = shlex.shlex(text, posix=True, punctuation_chars=";&")
            lexer.whitespace_split = True
            words: list[str] = []
            for token in [*lexer, ";"]:
                if token in (";", "&&", "&"):
                    if words and words[0] == "armctl":
                        commands.append(words)
                    words = []
                else:
                    words.append(token)
    return commands


def test_the_readme_shows_armctl_commands() -> None:
    verbs = {words[1] for words in readme_armctl_commands() if len(words) > 1}
    assert {"launch", "run", "episode", "plan", "bag"} <= verbs, verbs


@pytest.mark.parametrize("words", readme_armctl_commands(), ids=" ".join)
def test_every_readme_armctl_option_is_in_the_verbs_help(words: list[str]) -> None:
    path, parser = _verb_parser(words[1:])
    assert path, f"{' '.join(words)}: {words[1]!r} is no armctl verb"
    help_text = parser.format_help()
    rest = words[1 + len(path):]
    for word in rest:
        if word == "--ros-args":       # the node's arguments from here on
            break
        option = word.split("=")[0]
        if option.startswith("--"):
            assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", help_text), \
                f"`{' '.join(words)}`: {option} is not in `armctl {' '.join(path)} --help`"


def test_the_leaderboards_default_output_is_not_the_tracked_doc() -> None:
    """Issue 21 item 10: a plain `armctl benchmark leaderboard` overwrote docs/leaderboard.md."""
    args = _armctl_parser().parse_args(["benchmark", "leaderboard"])
    assert args.out == Path("out/leaderboard.md")
    docs = [words for words in readme_armctl_commands() if words[1:3] == ["benchmark",
                                                                          "leaderboard"]]
    assert docs and all("docs/leaderboard.md" in words for words in docs), docs
