"""The cooperative updates of one instant, solved as one batched fit."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import simpy

from missionsim.search.cooperative import newton_step
from missionsim.search.subspace import subspace_steps

if TYPE_CHECKING:
    from missionsim.mission.context import MissionContext

#: the step cap of the uncapped solve (m): the model's own minimiser
UNCAPPED_M = 1e9


class UpdateBatch:
    """The cooperative updates requested at one instant, solved by one ``newton_step`` call.

    Every cooperative vehicle asks at its fix; all fixes of a cycle share one instant, so
    the team's updates are one batched fit (B = vehicles updating). Each vehicle fits its
    own Optdata about its own believed position: batching changes no result. With
    ``mission.recovery.subspace_fit`` the fits that are not well posed are made on the span
    their readings determine (``missionsim.search.subspace``).
    """

    def __init__(self, ctx: MissionContext):
        self.ctx = ctx
        self._waiting: list[tuple] = []

    def request(self, vehicle, center: np.ndarray) -> simpy.Event:
        """An event whose value is ``(step, status, cond, reading_times, unobserved,
        repaired, minimiser)`` for ``vehicle`` (``unobserved``: the least observable unit
        direction of a subspace fit, or None; ``repaired``: the fit had no minimum, its
        Hessian was repaired; ``minimiser``: the uncapped step's target when the step is
        to be solved within the water box, else None)."""
        ev = self.ctx.env.event()
        if not self._waiting:
            solve = self.ctx.env.timeout(0.0)
            solve.callbacks.append(self._solve)
        self._waiting.append((vehicle, np.asarray(center, float), ev))
        return ev

    def _solve(self, _event) -> None:
        waiting, self._waiting = self._waiting, []
        inputs = [v.fit_inputs() for v, _, _ in waiting]
        m = max(1, max(len(vals) for _, vals, _ in inputs))
        dims = self.ctx.dims
        pts = np.zeros((len(waiting), m, dims))
        vals = np.zeros((len(waiting), m))
        mask = np.zeros((len(waiting), m), bool)
        for b, (p, v, _) in enumerate(inputs):
            pts[b, : len(v)], vals[b, : len(v)], mask[b, : len(v)] = p, v, True
        centers = np.array([c for _, c, _ in waiting])
        if self.ctx.mission.recovery.subspace_fit:
            res = subspace_steps(pts, vals, centers, self.ctx.search, mask)
            dims_used = res.rank
        else:
            res = newton_step(pts, vals, centers, self.ctx.search, mask)
            dims_used = None
        minimiser = self._minimisers(pts, vals, centers, mask, res.step)
        for b, (_, _, ev) in enumerate(waiting):
            unobserved = (res.unobserved[b] if dims_used is not None and dims_used[b] < dims
                          else None)
            ev.succeed((res.step[b], int(res.status[b]), float(res.cond[b]), inputs[b][2],
                        unobserved, bool(res.repaired[b]), minimiser.get(b)))

    def _minimisers(self, pts, vals, centers, mask, steps) -> dict:
        """``mission.step_bounds: solve``: the model's minimiser (the target of the uncapped
        step) of each member whose capped step leaves the water box, for the step solved
        within it (``missionsim.mission.bounded_step``); {} otherwise."""
        water = self.ctx.vehicle_view.water
        if self.ctx.mission.step_bounds != "solve" or water is None:
            return {}
        target = centers + steps
        out = (target < np.asarray(water[0])) | (target > np.asarray(water[1]))
        idx = np.flatnonzero(out.any(axis=1))
        if not len(idx):
            return {}
        spec = self.ctx.search.model_copy(update={"max_step_m": UNCAPPED_M})
        if self.ctx.mission.recovery.subspace_fit:
            res = subspace_steps(pts[idx], vals[idx], centers[idx], spec, mask[idx])
        else:
            res = newton_step(pts[idx], vals[idx], centers[idx], spec, mask[idx])
        return {int(b): (centers[b] + res.step[k]).tolist() for k, b in enumerate(idx)}
