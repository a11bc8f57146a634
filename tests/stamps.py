"""What the load test and ``bench/bench_load.py`` count in a recorded bag (rosbags only)."""

from __future__ import annotations

import itertools
from pathlib import Path


def joint_state_holes(bag: Path) -> tuple[int, int]:
    """(holes, states): 1 ms periods missing between the recorded /joint_states stamps."""
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        stamps = [t for _, t, _ in reader.messages(connections=conns)]
    holes = sum(max(0, round((b - a) / 1e6) - 1) for a, b in itertools.pairwise(stamps))
    return holes, len(stamps)
