"""Files of the disk caches that check themselves: each written whole (``atomic_write``) with a
record of its size and SHA-256, and used only when the file on disk matches its record. A file
that does not (truncated, flipped bytes, emptied, its record garbled or missing) is reported in
one warning line and treated as missing, so that whoever wrote it builds it again: a damaged
cache heals on the next use instead of failing every later run the same way (a truncated
compiled library would crash the process that loads it).

Two forms: ``write_checked``/``read_checked`` for a file read back as bytes (a SLIP template, a
study's chunk, a planner's policies and graph; ``save_arrays``/``load_arrays`` for numpy
arrays in such a file), its record beside it in ``NAME.check``; ``record_of``/``matches`` for a file
used in place (a compiled library, which ``ctypes`` loads by path), its record kept by the
caller (the library's metadata, itself checked by ``dump_checked``/``load_checked``).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import warnings
import zipfile
from pathlib import Path
from typing import Any

from .atomic_write import atomic_path

__all__ = ["record_of", "matches", "write_checked", "read_checked", "dump_checked", "load_checked",
           "warn_damaged", "save_arrays", "load_arrays"]

#: the ending of a file's record beside it
CHECK = ".check"


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _record(data: bytes) -> dict[str, Any]:
    """The record of ``data``: its size [bytes] and SHA-256."""
    return {"size": len(data), "sha256": _digest(data)}


def record_of(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The record of the file at ``path`` (``_record``)."""
    return _record(Path(path).read_bytes())


def matches(path: str | os.PathLike[str], record: Any) -> bool:
    """Whether the file at ``path`` is the one ``record`` describes (False if it cannot be
    read, or the record is not one)."""
    if not isinstance(record, dict) or not isinstance(record.get("size"), int):
        return False
    try:
        if os.path.getsize(path) != record["size"]:
            return False  # the cheap test first: a truncated file is not read
        return record_of(path) == {"size": record["size"], "sha256": record.get("sha256")}
    except OSError:
        return False


def warn_damaged(what: str, path: str | os.PathLike[str]) -> None:
    """The one line that says a cached file failed its check and is built again."""
    warnings.warn(f"slipopt: the cached {what} {str(path)!r} failed its check (damaged or "
                  "incomplete); building it again", RuntimeWarning, stacklevel=3)


def write_checked(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` and its record to ``path.check``, each atomically (the
    record last: a reader that sees it sees the whole file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, path.suffix) as tmp:
        tmp.write_bytes(data)
    rec = path.with_name(path.name + CHECK)
    with atomic_path(rec) as tmp:
        tmp.write_text(json.dumps(_record(data)))


def read_checked(path: str | os.PathLike[str], what: str) -> bytes | None:
    """The bytes at ``path`` if they match their record; None if the file is missing, and
    None with a warning (``warn_damaged``) if it or its record is damaged."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        record = json.loads(path.with_name(path.name + CHECK).read_text())
        data = path.read_bytes()
    except (OSError, ValueError, UnicodeDecodeError):
        record, data = None, b""
    if not isinstance(record, dict) or record != _record(data):
        warn_damaged(what, path)
        return None
    return data


def save_arrays(path: str | os.PathLike[str], arrays: dict[str, Any], compress: bool = False) -> None:
    """Write the numpy ``arrays`` to ``path`` as one ``.npz`` (``compress``: zipped), checked as
    ``write_checked``."""
    import numpy as np

    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    write_checked(path, buf.getvalue())


def load_arrays(path: str | os.PathLike[str], what: str) -> dict[str, Any] | None:
    """The arrays ``save_arrays`` wrote at ``path``; None when there is none, and None after a
    warning (``warn_damaged``) when it is damaged, or whole but not an array file."""
    import numpy as np

    data = read_checked(path, what)
    if data is None:
        return None
    try:
        with np.load(io.BytesIO(data)) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        warn_damaged(what, path)
        return None


def dump_checked(path: str | os.PathLike[str], value: dict[str, Any]) -> None:
    """Write the JSON object ``value`` to ``path`` atomically with its own hash inside, so
    that ``load_checked`` can tell it whole."""
    body = json.dumps(value, sort_keys=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({"value": value, "sha256": _digest(body.encode())}))


def load_checked(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The JSON object ``dump_checked`` wrote at ``path``, or None when it is missing or does
    not match its hash (the caller warns and builds it again)."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(d, dict) or not isinstance(d.get("value"), dict):
        return None
    body = json.dumps(d["value"], sort_keys=True)
    return d["value"] if d.get("sha256") == _digest(body.encode()) else None
