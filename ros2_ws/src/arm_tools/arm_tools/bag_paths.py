"""Which bag a path names, as rosbag2 accepts it: every bag verb resolves its argument here.

::

    from arm_tools.bag_paths import resolve_bag

    resolve_bag("out/demo/bag")                  # the bag directory itself
    resolve_bag("out/demo/bag/bag.mcap")         # one of its storage files -> out/demo/bag
    resolve_bag("out/demo/bag/metadata.yaml")    # its metadata -> out/demo/bag

A rosbag2 bag is a directory holding ``metadata.yaml`` and its storage files (``.mcap``,
``.db3``). Anything else gets a plain answer: no such path (``FileNotFoundError``), a
directory that is not a bag but holds bags (named), a directory or storage file without
``metadata.yaml`` (its recorder did not close it: ``armctl bag recover``), or a file that is
no part of a bag (``BagError``). A storage file of a split bag names its whole bag.
"""

from __future__ import annotations

from pathlib import Path

from arm_tools.errors import BagError

METADATA = "metadata.yaml"
STORAGE_SUFFIXES = (".mcap", ".db3")


def _storage_files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.iterdir() if p.suffix in STORAGE_SUFFIXES)


def _unclosed(what: Path) -> BagError:
    return BagError(f"{str(what)!r} has no {METADATA} beside it: its recorder did not close "
                    f"the bag; 'armctl bag recover {what} -o NEW_DIR' copies what is readable")


def resolve_bag(path: str | Path) -> Path:
    """The bag directory that ``path`` names (see the module docstring)."""
    given = Path(path)
    if not given.exists():
        raise FileNotFoundError(f"no bag at {str(given)!r}: no such file or directory")
    if given.is_file():
        if given.name == METADATA or given.suffix in STORAGE_SUFFIXES:
            if (given.parent / METADATA).is_file():
                return given.parent
            raise _unclosed(given)
        raise BagError(f"{str(given)!r} is not a bag: a rosbag2 bag is a directory with "
                       f"{METADATA}, or one of its {'/'.join(STORAGE_SUFFIXES)} files")
    if (given / METADATA).is_file():
        return given
    if _storage_files(given):
        raise _unclosed(given)
    inside = sorted(str(p.parent) for p in given.glob(f"*/{METADATA}"))
    if inside:
        holds = "one" if len(inside) == 1 else "some"
        raise BagError(f"{str(given)!r} is not a bag, but holds {holds}: {', '.join(inside)}")
    raise BagError(f"{str(given)!r} is a directory, not a rosbag2 bag (no {METADATA}, no "
                   f"{'/'.join(STORAGE_SUFFIXES)} file)")
