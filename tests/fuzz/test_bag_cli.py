"""Fuzz ``armctl bag info|report|play|recover`` with damaged bag directories: truncated or
byte-flipped MCAP, missing or corrupt metadata.yaml, a wrong storage id, a renamed data file,
an empty directory, a file instead of a directory.

Outcome: exit 0 (the damage left a readable bag) or exit 2 with ``armctl: error: ...`` naming
the bag; never a traceback, never a hang. The generated examples run ``arm_tools.cli.main``
in this process (an ``armctl`` process costs ~1 s of start-up, 10 000 of them would take hours);
``test_bag_verbs_as_processes`` runs the real executable on a sample of the same inputs.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import signal
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import arm_tools.cli as arm_cli
import pytest
import yaml
from arm_tools.cli import main as armctl_main
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz.fuzzlib import counts, fuzz_settings

VERBS = ("info", "report", "play", "recover")
HANG_BOUND_S = 120
INTERFACE = "armctl bag {verb} (damaged bags)"


@dataclass(frozen=True)
class Damage:
    """How one bag directory is damaged (applied to a copy of the valid bag)."""

    kind: str
    offset: float = 0.0           # where, as a fraction of the file
    data: bytes = b""
    text: str = ""


damages = st.one_of(
    st.builds(Damage, st.just("truncate"), st.floats(0.0, 1.0)),
    st.builds(Damage, st.just("flip"), st.floats(0.0, 1.0), st.binary(min_size=1, max_size=16)),
    st.builds(Damage, st.just("no_metadata")),
    st.builds(Damage, st.just("metadata_text"), text=st.text(max_size=200)),
    st.builds(Damage, st.just("metadata_cut"), st.floats(0.0, 1.0)),
    st.builds(Damage, st.just("storage_id"), text=st.text(max_size=20)),
    st.builds(Damage, st.just("metadata_key"), st.floats(0.0, 1.0), text=st.text(max_size=12)),
    st.builds(Damage, st.just("rename_db3")),
    st.builds(Damage, st.just("no_data")),
    st.builds(Damage, st.just("empty_dir")),
    st.builds(Damage, st.just("a_file")),
    st.builds(Damage, st.just("truncate_no_metadata"), st.floats(0.0, 1.0)))


def _drop_path(doc: Any, where: float, replacement: str) -> Any:
    """Replace one value of the metadata document (chosen by ``where``) by a string."""
    paths: list[tuple[Any, Any]] = []

    def walk(node: Any) -> None:
        items = node.items() if isinstance(node, dict) else (
            enumerate(node) if isinstance(node, list) else [])
        for key, value in items:
            paths.append((node, key))
            walk(value)

    walk(doc)
    if paths:
        node, key = paths[min(len(paths) - 1, int(where * len(paths)))]
        node[key] = replacement
    return doc


def damage_bag(valid: Path, target: Path, damage: Damage) -> Path:
    """A damaged copy of ``valid`` at ``target`` (the bag path to give armctl)."""
    if target.exists():
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    if damage.kind == "a_file":
        target.write_bytes(damage.data or b"not a bag")
        return target
    shutil.copytree(valid, target)
    mcap = next(target.glob("*.mcap"))
    meta = target / "metadata.yaml"
    kind = damage.kind
    if kind in ("truncate", "truncate_no_metadata"):
        blob = mcap.read_bytes()
        mcap.write_bytes(blob[: int(damage.offset * len(blob))])
        if kind == "truncate_no_metadata":
            meta.unlink()
    elif kind == "flip":
        flipped = bytearray(mcap.read_bytes())
        at = min(len(flipped) - len(damage.data), int(damage.offset * len(flipped)))
        flipped[at: at + len(damage.data)] = bytes(b ^ 0xFF for b in damage.data)
        mcap.write_bytes(bytes(flipped))
    elif kind == "no_metadata":
        meta.unlink()
    elif kind == "metadata_text":
        meta.write_text(damage.text, encoding="utf-8", errors="surrogatepass")
    elif kind == "metadata_cut":
        text = meta.read_text()
        meta.write_text(text[: int(damage.offset * len(text))])
    elif kind == "storage_id":
        doc = yaml.safe_load(meta.read_text())
        doc["rosbag2_bagfile_information"]["storage_identifier"] = damage.text
        meta.write_text(yaml.safe_dump(doc))
    elif kind == "metadata_key":
        doc = _drop_path(yaml.safe_load(meta.read_text()), damage.offset, damage.text)
        meta.write_text(yaml.safe_dump(doc))
    elif kind == "rename_db3":
        mcap.rename(mcap.with_suffix(".db3"))
    elif kind == "no_data":
        mcap.unlink()
    elif kind == "empty_dir":
        shutil.rmtree(target)
        target.mkdir()
    return target


@pytest.fixture(scope="module")
def cached_parser() -> Iterator[None]:
    """``armctl``'s parser built once: its entry-point scan costs ~50 ms a call, more than
    most damaged bags take (``main`` itself, its error handling included, runs unchanged)."""
    build = arm_cli.build_parser
    parser = build(["bag", "info", "x"])
    arm_cli.build_parser = lambda argv=None: parser
    try:
        yield
    finally:
        arm_cli.build_parser = build


@pytest.fixture(scope="module")
def valid_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short headless episode's bag (the graph's topics)."""
    out = tmp_path_factory.mktemp("episode")
    code = armctl_main(["episode", "--controller", "torque_limited", "--torque-limit", "30,40",
                        "--duration", "0.03", "--no-plots", "--out", str(out / "ep")])
    assert code == 0
    bags = [p.parent for p in (out / "ep").rglob("metadata.yaml")]
    assert bags, list((out / "ep").rglob("*"))
    return bags[0]


class _HangError(Exception):
    pass


@contextlib.contextmanager
def _bound(seconds: int) -> Iterator[None]:
    def on_alarm(_signum: int, _frame: FrameType | None) -> None:
        raise _HangError

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def argv(verb: str, bag: Path, work: Path) -> list[str]:
    if verb == "report":
        return ["bag", "report", str(bag), "--out", str(work / "report")]
    if verb == "play":
        return ["bag", "play", str(bag), "-r", "1000"]
    if verb == "recover":
        return ["bag", "recover", str(bag), "-o", str(work / "recovered")]
    return ["bag", "info", str(bag)]


def check_outcome(verb: str, code: int | None, stderr: str, damage: Damage) -> None:
    c = counts(INTERFACE.format(verb=verb))
    if "Traceback" in stderr:
        c.crashes += 1
        raise AssertionError(f"{verb} {damage}: traceback\n{stderr[-3000:]}")
    assert code in (0, 2), f"{verb} {damage}: exit {code}\n{stderr[-3000:]}"
    if code == 2:
        c.errors += 1
        assert "armctl: error:" in stderr and "bag" in stderr.lower(), (
            f"{verb} {damage}: unclear error {stderr[-2000:]!r}")


@fuzz_settings(200, 10_000)
@given(verb=st.sampled_from(VERBS), damage=damages)
@example(verb="info", damage=Damage("no_metadata"))
@example(verb="info", damage=Damage("storage_id", text="sqlite3"))
@example(verb="play", damage=Damage("truncate", 0.5))
@example(verb="report", damage=Damage("truncate", 0.5))
@example(verb="recover", damage=Damage("truncate_no_metadata", 0.5))
@example(verb="info", damage=Damage("metadata_text", text="[1, 2"))
@example(verb="report", damage=Damage("flip", 0.90625, b"\x00"))        # UnicodeDecodeError
@example(verb="play", damage=Damage("metadata_key", 0.265625, text=""))  # a topic named ''
@example(verb="info", damage=Damage("metadata_key", 0.5, text=""))       # a count of ''
@example(verb="recover", damage=Damage("flip", 0.9375, b"\x00"))       # a damaged string
@example(verb="info", damage=Damage("metadata_key", 0.0703125, text=""))  # close() fails
def test_bag_verbs(valid_bag: Path, cached_parser: None,
                   tmp_path_factory: pytest.TempPathFactory, verb: str, damage: Damage) -> None:
    work = tmp_path_factory.getbasetemp() / "bagw"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    bag = damage_bag(valid_bag, work / "bag", damage)
    c = counts(INTERFACE.format(verb=verb))
    c.tried += 1
    out, err = io.StringIO(), io.StringIO()
    code: int | None = None
    try:
        with _bound(HANG_BOUND_S), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            code = armctl_main(argv(verb, bag, work))
    except _HangError:
        c.hangs += 1
        raise AssertionError(f"{verb} {damage}: no exit in {HANG_BOUND_S} s") from None
    except BaseException as exc:
        c.crashes += 1
        raise AssertionError(f"{verb} {damage}: {type(exc).__name__} escaped: {exc}") from exc
    check_outcome(verb, code, err.getvalue(), damage)


@fuzz_settings(1, 25)
@given(damage=damages)
@example(damage=Damage("no_metadata"))
@example(damage=Damage("truncate", 0.5))
def test_bag_verbs_as_processes(valid_bag: Path, tmp_path_factory: pytest.TempPathFactory,
                                ros_env: dict[str, str], damage: Damage) -> None:
    """The real ``armctl`` executable, every verb, on a sample of the damaged bags."""
    work = tmp_path_factory.getbasetemp() / "bagp"
    for verb in VERBS:
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        bag = damage_bag(valid_bag, work / "bag", damage)
        c = counts(f"armctl bag {verb} (processes)")
        c.tried += 1
        try:
            proc = subprocess.run(["armctl", *argv(verb, bag, work)], env=ros_env, text=True,
                                  capture_output=True, timeout=HANG_BOUND_S)
        except subprocess.TimeoutExpired:
            c.hangs += 1
            raise AssertionError(f"armctl bag {verb} {damage}: no exit in {HANG_BOUND_S} s"
                                 ) from None
        if "Traceback" in proc.stderr:
            c.crashes += 1
        assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
        assert proc.returncode in (0, 2), (proc.returncode, proc.stderr[-2000:])
        if proc.returncode == 2:
            c.errors += 1
            assert "armctl: error:" in proc.stderr and "bag" in proc.stderr.lower()

