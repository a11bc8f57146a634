"""Repair the ROS 2 Jazzy wheels' CMake exports inside one virtual environment.

The wheels were built in a manylinux container: their generated
``share/<pkg>/cmake/*Export.cmake`` files name that builder's Python include directory and
numpy include directory (``/opt/python/cp311-cp311/...``) in INTERFACE_INCLUDE_DIRECTORIES,
so CMake's generate step fails with "Imported target ... includes non-existent path" when an
interface package (arm_interfaces) is built against them. This rewrites those two paths to the
venv interpreter's own, and only under ``VENV/share``. It is idempotent and prints what it did.

Usage: ``VENV/bin/python scripts/repair_ros_wheels.py`` (run with the venv's interpreter).
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

# The builder's prefix as it appears in the wheels, e.g. /opt/python/cp311-cp311.
_BUILDER = re.compile(r"/opt/python/cp3\d+-cp3\d+")


def _replacements() -> list[tuple[re.Pattern[str], str]]:
    import numpy

    return [
        (re.compile(_BUILDER.pattern + r"/lib/python3\.\d+/site-packages/numpy/_core/include"),
         numpy.get_include()),
        (re.compile(_BUILDER.pattern + r"/include/python3\.\d+"), sysconfig.get_paths()["include"]),
    ]


def repair(prefix: Path) -> int:
    """Rewrite the builder's paths in ``prefix/share/**/*.cmake``; returns files changed."""
    changed = 0
    rules = _replacements()
    for path in sorted((prefix / "share").glob("*/cmake/*.cmake")):
        text = path.read_text()
        if "/opt/python/" not in text:
            continue
        new = text
        for pattern, replacement in rules:
            new = pattern.sub(replacement.replace("\\", "/"), new)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


def main() -> int:
    prefix = Path(sys.prefix)
    if prefix == Path(sys.base_prefix):
        print("repair_ros_wheels: run this with the virtual environment's python", file=sys.stderr)
        return 2
    changed = repair(prefix)
    left = [p for p in (prefix / "share").glob("*/cmake/*.cmake")
            if "/opt/python/" in p.read_text()]
    print(f"repair_ros_wheels: {changed} CMake export file(s) repaired under {prefix / 'share'}")
    if left:
        print(f"repair_ros_wheels: builder paths remain in {[str(p) for p in left[:5]]}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
