"""The manoeuvres requested at one simulated instant, planned together.

Every cooperative vehicle plans its step right after its update; the updates of one
cycle share one instant (the fixes fall on the cycle grid, ``cycle.positioning_s`` after
each cycle's start, whatever a vehicle's acoustic clock does), so the team's plans of a
cycle are requested at the same ``env.now``. :class:`PlanBatch` collects them and, once
every vehicle resumed at that instant has asked (a zero-delay event scheduled by the first
request, which SimPy runs after the events already due at that instant), hands each
planner its problems at once (``manoeuvre.plan_all``: DPIP's ``plan_many``, vectorised
over the vehicles). No simulated time passes and nothing waits for a later instant, so
the timing of the mission is the same as planning one step at a time
(``mission.batch_plans: false``, which hands the planner one problem at a time through
the same ``plan_all``), and so are the plans: each problem of a batch is solved by the
same arithmetic as alone (tested: the event logs are identical).
"""

from __future__ import annotations

import simpy

from missionsim.mission.manoeuvre import plan_all, step_outcome, step_time


class PlanBatch:
    """Plan requests of one instant, solved per planner by one ``plan_all`` call."""

    def __init__(self, ctx):
        self.ctx = ctx
        self._waiting: list[tuple] = []

    def request(self, planner, start, target, length_m: float) -> simpy.Event:
        """An event whose value is the step's ``manoeuvre.StepPlan``."""
        ev = self.ctx.env.event()
        tf = step_time(self.ctx.mission, planner, start, target, length_m)
        if not self.ctx.mission.batch_plans:
            ev.succeed(self._outcome(start, target, tf, plan_all(planner,
                                                                 [(start, target, tf)])[0]))
            return ev
        if not self._waiting:
            solve = self.ctx.env.timeout(0.0)
            solve.callbacks.append(self._solve)
        self._waiting.append((planner, start, target, tf, ev))
        return ev

    def _outcome(self, start, target, tf, primary):
        return step_outcome(self.ctx, start, target, tf, primary)

    def _solve(self, _event) -> None:
        waiting, self._waiting = self._waiting, []
        by_planner: dict[int, list] = {}
        for k, (planner, *_rest) in enumerate(waiting):
            by_planner.setdefault(id(planner), []).append(k)
        plans: list = [None] * len(waiting)
        for ks in by_planner.values():
            planner = waiting[ks[0]][0]
            got = plan_all(planner, [waiting[k][1:4] for k in ks])
            for k, m in zip(ks, got, strict=True):
                plans[k] = m
        for (_, start, target, tf, ev), primary in zip(waiting, plans, strict=True):
            ev.succeed(self._outcome(start, target, tf, primary))
