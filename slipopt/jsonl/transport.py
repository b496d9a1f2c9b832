"""The JSON-lines transport: decoding one line, the error line, and the loops that read lines,
hand them to a ``Service`` and write one answer per line, in order (the contract of
``slipopt.jsonl``). A JSON-lines command is a ``Service`` on this transport: it knows nothing of
how lines are read, limited, gathered or written.
"""

from __future__ import annotations

import json
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import IO, NoReturn

from ..quantities import MAX_NESTING, excerpt, nesting
from ..terminal import on_terminal

__all__ = ["decode_line", "error_line", "Service", "safely", "internal_error", "run_lines",
           "serve", "quiet_exit", "StreamError", "MAX_LINE_BYTES", "MAX_DEPTH", "MAX_ERROR"]

#: the longest line answered [bytes]; a longer one is an error on its line
MAX_LINE_BYTES = 1 << 20
#: the deepest nesting of arrays and objects answered
MAX_DEPTH = MAX_NESTING
#: the longest error message written [characters]
MAX_ERROR = 400
# lines arriving within this of each other are answered together [s]
_GATHER_IDLE = 0.005
_GATHER_MAX = 0.05
_GROUP = 4096


def _no_duplicates(pairs):
    seen = {}
    for k, v in pairs:
        if k in seen:
            raise ValueError(f"duplicate field {excerpt(k)}")
        seen[k] = v
    return seen


def _no_constants(name):
    raise ValueError(f"{name} is not a number (JSON numbers are finite)")


def decode_line(raw) -> object:
    """The JSON value of one input line (bytes or str); ``ValueError`` saying why not."""
    if isinstance(raw, bytes):
        if len(raw) > MAX_LINE_BYTES:
            raise ValueError(f"line is longer than {MAX_LINE_BYTES} bytes")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ValueError(f"line is not UTF-8 text: byte 0x{raw[e.start]:02x} at position "
                             f"{e.start}") from None
    else:
        text = raw
        if len(text) > MAX_LINE_BYTES:
            raise ValueError(f"line is longer than {MAX_LINE_BYTES} bytes")
    # json's own scanner is linear in the line; the nesting is measured on what it returns
    try:
        value = json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constants,
                           parse_int=_integer)
    except json.JSONDecodeError as e:
        raise ValueError(f"not valid JSON: {e}") from None
    except RecursionError:
        raise ValueError(f"line nests arrays and objects deeper than {MAX_DEPTH} levels") from None
    if nesting(value) > MAX_DEPTH:
        raise ValueError(f"line nests arrays and objects deeper than {MAX_DEPTH} levels")
    return value


def _integer(digits: str) -> int | float:
    # an integer too long for int() (Python refuses more than 4300 digits) is a float, infinite
    # beyond the double range, so that the field that holds it says what is wrong with it
    return int(digits) if len(digits) <= 300 else float(digits)


def error_line(message) -> dict:
    """The answer to a line that cannot be answered."""
    message = str(message)
    if len(message) > MAX_ERROR:
        message = message[: MAX_ERROR - 40] + f"... ({len(message)} characters)"
    return {"status": "error", "error": message}


@dataclass
class Service:
    """A JSON-lines command: ``parse`` turns a decoded line into a request (``ValueError`` on bad
    input), ``answer`` answers a list of requests at once, one JSON-ready dict each."""

    name: str
    parse: Callable[[object], object]
    answer: Callable[[list], list]


def safely(fn, *args) -> dict:
    try:
        return fn(*args)
    except ValueError as e:
        return error_line(e)
    except Exception as e:  # the contract: every line gets its answer
        return error_line(internal_error(e))


def internal_error(e: Exception) -> str:
    return f"internal error, please report it: {type(e).__name__}: {e}"


def _parsed(service: Service, raw):
    """The service's request for one raw line, or the ``ValueError`` saying why there is none."""
    try:
        return service.parse(decode_line(raw))
    except ValueError as e:
        return e
    except Exception as e:  # the contract: every line gets its answer
        return ValueError(internal_error(e))


def _blank(raw) -> bool:
    return not raw.strip()


def run_lines(lines: Iterable, out: IO[str], service: Service) -> int:
    """Answer every non-blank line of ``lines`` (str or bytes) on ``out``, in order, in groups
    of up to 4096 lines; returns the number of lines answered. The library form of ``serve``."""
    n = 0
    group: list = []

    def flush():
        nonlocal group
        if group:
            _write(out, service.answer(group))
            group = []

    for raw in lines:
        if _blank(raw):
            continue
        n += 1
        group.append(_parsed(service, raw.rstrip(b"\r\n") if isinstance(raw, bytes) else raw))
        if len(group) >= _GROUP:
            flush()
    flush()
    return n


class StreamError(Exception):
    """The input cannot be read or the output cannot be written (not a bad line: the command
    ends, with one line saying why)."""


#: bytes a pipe takes in one write, whole or not at all (POSIX PIPE_BUF, Linux's value)
_ATOMIC = 4096


def _write(out: IO[str], answers: list) -> None:
    text = "".join(json.dumps(a, allow_nan=False) + "\n" for a in answers)
    try:
        fd = out.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None
    if fd is None:  # an in-memory stream (run_lines in Python)
        out.write(text)
        out.flush()
        return
    out.flush()
    _write_lines(fd, text.encode("utf-8"))


def _write_lines(fd: int, data: bytes) -> None:
    """Write ``data`` (whole lines) to ``fd`` in pieces of whole lines of at most ``_ATOMIC``
    bytes where the lines allow: a pipe takes each piece whole or not at all, so an
    interruption (Ctrl-C with the reader behind) never leaves half a line."""
    start = 0
    while start < len(data):
        end = start + _ATOMIC
        if end < len(data):
            cut = data.rfind(b"\n", start, end)
            end = cut + 1 if cut >= start else data.index(b"\n", end) + 1
        piece = memoryview(data)[start:end]
        while piece:  # a piece longer than _ATOMIC (one long line) may go out in parts
            piece = piece[os.write(fd, piece):]
        start = end


class _Reader(threading.Thread):
    """Reads binary lines into a queue (``None`` at the end), cutting a line that exceeds
    ``MAX_LINE_BYTES`` to an error marker and skipping the rest of it."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream, self.lines = stream, queue.Queue(maxsize=4 * _GROUP)

    def run(self):
        try:
            while True:
                raw = self.stream.readline(MAX_LINE_BYTES + 1)
                if not raw:
                    break
                if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
                    while True:  # drop the rest of the long line
                        rest = self.stream.readline(1 << 16)
                        if not rest or rest.endswith(b"\n"):
                            break
                    raw = b"x" * (MAX_LINE_BYTES + 1)  # answered as too long
                if not _blank(raw):
                    self.lines.put(raw.rstrip(b"\r\n"))
        except OSError as e:
            self.lines.put(e)
        self.lines.put(None)


def _gather(lines: queue.Queue):
    """The next group of lines: the first as it comes, then every line that follows within
    ``_GATHER_IDLE`` of the last (at most ``_GATHER_MAX`` after the first); ``None`` at the
    end. A read error of the reader is a ``StreamError``."""
    first = lines.get()
    if isinstance(first, OSError):
        raise StreamError(f"cannot read the input: {first.strerror or first}")
    if first is None:
        return None
    group = [first]
    start = time.monotonic()
    while len(group) < _GROUP:
        left = _GATHER_MAX - (time.monotonic() - start)
        if left <= 0:
            break
        try:
            nxt = lines.get(timeout=min(_GATHER_IDLE, left))
        except queue.Empty:
            break
        if nxt is None or isinstance(nxt, OSError):
            lines.put(nxt)  # seen again by the next call
            break
        group.append(nxt)
    return group


def serve(stream, out: IO[str], service: Service, total: int | None = None,
          progress: bool | None = None) -> int:
    """Answer the binary line stream ``stream`` on ``out`` under the contract of the module
    doc; returns the number of lines answered. ``total`` (lines, when known) sizes the progress
    bar, shown on a terminal's standard error once the input proves long."""
    if progress is None:
        progress = on_terminal()
    reader = _Reader(stream)
    reader.start()
    n, bar = 0, None
    while True:
        group = _gather(reader.lines)
        if group is None:
            break
        answers = service.answer([_parsed(service, raw) for raw in group])
        try:
            _write(out, answers)
        except BrokenPipeError:
            quiet_exit(141)
        except OSError as e:
            raise StreamError(f"cannot write the output: {e.strerror or e}") from None
        n += len(group)
        if progress and bar is None and (n >= 1000 or (total or 0) >= 1000):
            bar = _bar(total, service.name, n)
        if bar is not None:
            bar.update(len(group))
    if bar is not None:
        bar.close()
    return n


def _bar(total, name, done):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=f"slipopt {name}", unit="line", file=sys.stderr,
                dynamic_ncols=True)


def quiet_exit(code: int) -> NoReturn:
    """End now, without flushing what can no longer be written."""
    try:
        if sys.stderr is not None:
            sys.stderr.flush()
    finally:
        os._exit(code)
