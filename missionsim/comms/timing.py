"""Timed SimPy events with a chosen priority, for ordering events at one instant.

SimPy orders events at the same time by priority, then by scheduling order. The comms
package uses three levels: ``URGENT`` (a reception ends before anything else happens at
that instant, so back-to-back receptions do not count as a collision), ``NORMAL`` (what
``env.timeout`` uses) and ``LATE`` (a cycle-end broadcast runs after every ordinary event
at that instant, so it sees the samples taken then, whatever the processes' start order).
"""

from __future__ import annotations

from collections.abc import Callable

import simpy
from simpy.events import NORMAL, URGENT

LATE = NORMAL + 1

__all__ = ["LATE", "NORMAL", "URGENT", "call_at", "timeout"]


class _Timed(simpy.Event):
    """An event that triggers itself ``delay`` s from now at ``priority`` (like Timeout)."""

    def __init__(self, env: simpy.Environment, delay: float, priority: int, value=None):
        if delay < 0:
            raise ValueError(f"negative delay {delay}")
        # NOTE: as simpy.Timeout.__init__ (SimPy 4.1), which fixes the priority to NORMAL.
        # SimPy's public API has no timed event at another priority: succeed(), fail() and
        # trigger() all schedule now at NORMAL, and Environment.step reads the outcome
        # fields set here. pyproject.toml bounds simpy to the 4.1 series for this reason,
        # and tests/test_timing_events.py checks these events against simpy.Timeout.
        self.env = env
        self.callbacks = []
        self._value = value
        self._ok = True
        env.schedule(self, priority, delay)


def timeout(env: simpy.Environment, delay: float, priority: int = NORMAL, value=None):
    """A timeout event at ``priority`` (``yield`` it in a process)."""
    return _Timed(env, delay, priority, value)


def call_at(env: simpy.Environment, delay: float, priority: int,
            callback: Callable[[simpy.Event], None], value=None) -> None:
    """Call ``callback(event)`` ``delay`` s from now, ``event.value`` being ``value``.

    No process and no closure: the cheapest timed call SimPy allows.
    """
    _Timed(env, delay, priority, value).callbacks.append(callback)
