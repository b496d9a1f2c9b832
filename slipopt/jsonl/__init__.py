"""The JSON-lines interface: one request object per line in, one answer line out.

``transport`` reads, decodes, limits and writes the lines; each command is a ``Service`` on it
(``step``: ``STEP``, ``deadbeat``: ``DEADBEAT``).

The contract every JSON-lines command keeps (``slipopt step``, ``slipopt deadbeat``):

* exactly one output line per non-blank input line, in input order, whatever the line holds;
* a line that cannot be answered gives ``{"status": "error", "error": "..."}``, naming the field
  and repeating at most a short excerpt of what it was given;
* input is decoded line by line (a byte that is not UTF-8 is an error on its line); a number
  field takes a JSON number and nothing else; duplicate keys are an error; a line longer than
  ``MAX_LINE_BYTES`` or nested deeper than ``MAX_DEPTH`` is an error;
* input is decoded in time linear in its length (json's own scanner; the nesting is measured
  on the decoded value), and every number is checked against its documented range
  (docs/conventions.md, "Input ranges");
* output goes out in whole lines, written in pieces a pipe takes whole: a Ctrl-C (exit 130)
  with the reader behind never leaves half a line;
* the process exits 0 after answering every line, unless the streams fail: a write to a
  closed pipe ends the process quietly (exit 141), any other read or write error with one line
  on standard error and exit 2;
* lines that arrive together are answered together (``Service.answer``: ``slipopt step``
  batches exact steps on flat ground through ``step_batch``), but a line that arrives alone is
  answered at once, within about 50 ms of the time it takes.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import IO

from . import transport
from .deadbeat_service import DEADBEAT
from .step_service import STEP, handle
from .transport import MAX_DEPTH, MAX_LINE_BYTES, Service, decode_line, error_line

__all__ = ["handle", "run_lines", "serve", "decode_line", "Service", "STEP", "DEADBEAT",
           "MAX_LINE_BYTES", "MAX_DEPTH", "error_line"]


def run_lines(lines: Iterable, out: IO[str], service: Service = STEP) -> int:
    """``transport.run_lines`` with ``slipopt step`` by default: answer every non-blank line of
    ``lines`` on ``out``; returns the number of lines answered."""
    return transport.run_lines(lines, out, service)


def serve(stream, out: IO[str], service: Service = STEP, total: int | None = None,
          progress: bool | None = None) -> int:
    """``transport.serve`` with ``slipopt step`` by default (the contract above)."""
    return transport.serve(stream, out, service, total, progress)
