"""The problem files shipped with slipopt (``problems/``, installed as ``slipopt.problems``),
found by name from any working folder.

``resolve("terrains", "steps")`` is ``problems/terrains/steps.toml``; a path the user gives that
exists wins over a name, and a spec that is neither an existing file nor a known name is an
error listing the names there are. Names are names: letters, digits, ``_``, ``-`` and ``.``,
never a path.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources as _res
from pathlib import Path

from .quantities import excerpt, excerpt_path

__all__ = ["resolve", "names", "folder", "is_name", "KINDS"]

#: the kinds of problem file, each a folder of ``problems/``
KINDS = ("terrains", "studies", "deadbeat", "planning", "plants")
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}$")


def is_name(spec: str) -> bool:
    """Whether ``spec`` is a bare name (no folder, no ``..``)."""
    return bool(_NAME.match(spec)) and ".." not in spec


def folder(kind: str) -> Path:
    """The installed folder of one kind of problem file."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of problem file {kind!r}; kinds: {', '.join(KINDS)}")
    return _folder(kind)


@cache
def _folder(kind: str) -> Path:
    # the installed package does not move while it runs; finding it costs more than a solve
    return Path(str(_res.files("slipopt.problems").joinpath(kind)))


def names(kind: str) -> list[str]:
    """The names of the shipped files of ``kind``, without ``.toml``."""
    f = folder(kind)
    return sorted(p.stem for p in f.glob("*.toml")) if f.is_dir() else []


def resolve(kind: str, spec) -> Path:
    """The file ``spec`` names: an existing path as given; else the shipped file of that name
    (with or without ``.toml``, or as ``problems/KIND/NAME.toml`` written from the repository
    root); ``ValueError`` otherwise."""
    text = str(spec)
    what = {"terrains": "terrain", "studies": "study"}.get(kind, kind)
    if not text:
        raise ValueError(f"{what} file name is empty")
    if len(text) > 4096 or "\0" in text:
        raise ValueError(f"{what} file {excerpt_path(text)} is not a usable path")
    path = Path(text)
    try:
        if path.is_file():
            return path
        if path.is_dir():
            raise ValueError(f"{what} file {excerpt_path(text)} is a folder, not a file")
        if path.exists():
            raise ValueError(f"{what} file {excerpt_path(text)} is not a regular file")
    except OSError as e:  # a name the file system refuses (too long, ...)
        raise ValueError(f"{what} file {excerpt_path(text)} cannot be used: {e.strerror or e}") from None
    name = path.name[:-5] if path.name.endswith(".toml") else path.name
    if (is_name(text) or (path.parent.name == kind and is_name(path.name))):
        shipped = folder(kind) / f"{name}.toml"
        if shipped.is_file():
            return shipped
    if is_name(text) and not text.endswith(".toml"):
        raise ValueError(f"no {what} named {excerpt(text)}; shipped: {', '.join(names(kind))}")
    raise ValueError(f"{what} file {excerpt_path(text)} does not exist")
