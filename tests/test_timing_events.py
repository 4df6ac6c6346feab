"""The comms package's prioritised timed events behave as ``simpy.Timeout`` does, with
their own priority: the guard for building them from SimPy 4.1's event fields."""

from __future__ import annotations

import pytest
import simpy

from missionsim.comms.timing import LATE, NORMAL, URGENT, call_at, timeout


def test_a_normal_priority_event_is_indistinguishable_from_a_timeout():
    env = simpy.Environment()
    order = []

    def proc(name, make):
        value = yield make()
        order.append((env.now, name, value))

    env.process(proc("simpy", lambda: env.timeout(2.5, value="a")))
    env.process(proc("ours", lambda: timeout(env, 2.5, NORMAL, value="b")))
    env.run()
    assert order == [(2.5, "simpy", "a"), (2.5, "ours", "b")]  # scheduling order kept


def test_priorities_order_events_at_one_instant_and_only_there():
    env = simpy.Environment()
    seen = []
    for name, priority in (("late", LATE), ("normal", NORMAL), ("urgent", URGENT)):
        call_at(env, 1.0, priority, lambda ev, n=name: seen.append((env.now, n, ev.value)),
                value=name)
    call_at(env, 0.5, LATE, lambda ev: seen.append((env.now, "early-late", ev.value)))
    env.timeout(1.0).callbacks.append(lambda ev: seen.append((env.now, "timeout", None)))
    env.run()
    assert seen == [(0.5, "early-late", None), (1.0, "urgent", "urgent"),
                    (1.0, "normal", "normal"), (1.0, "timeout", None), (1.0, "late", "late")]


def test_a_timed_event_is_triggered_ok_and_processed_once():
    env = simpy.Environment()
    ev = timeout(env, 3.0, URGENT, value=7)
    assert ev.triggered and ev.ok and not ev.processed
    env.run()
    assert ev.processed and ev.value == 7 and env.now == 3.0


def test_a_negative_delay_is_refused():
    with pytest.raises(ValueError, match="negative"):
        timeout(simpy.Environment(), -1.0)
