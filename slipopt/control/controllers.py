"""Controllers built once per process: every caller that solves the same problem again (a
JSON-lines service, ``deadbeat_batch``'s row-by-row fallback) shares one ``Deadbeat`` per
``Settings``, which are frozen and hashable. Each solve is cold, so an answer never depends
on what was solved before."""

from __future__ import annotations

from .deadbeat import Deadbeat
from .settings import Settings

__all__ = ["controller"]

_BUILT: dict[Settings, Deadbeat] = {}


def controller(settings: Settings) -> Deadbeat:
    """The controller of ``settings``, built on first use."""
    ctrl = _BUILT.get(settings)
    if ctrl is None:
        ctrl = _BUILT[settings] = Deadbeat.from_settings(settings)
    return ctrl
