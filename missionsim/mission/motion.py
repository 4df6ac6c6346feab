"""One leg of a vehicle's motion between two position fixes: what it believes, where it is.

Dead reckoning (III.E): from the last fix the vehicle believes it moves along its plan, a
straight line at constant speed in the exhaustive phase, the planned manoeuvre (then
station keeping) in the cooperative phase. The true motion is the same displacement
rotated by the leg's heading error about the vertical (II.C) plus the water current::

    believed(t) = p_bel0  + d(t - t0)
    true(t)     = p_true0 + R d(t - t0) + current * (t - t0)

``d`` is either ``velocity * tau`` or a piecewise-linear path (the manoeuvre's node
positions, held at the last node after it ends).
"""

from __future__ import annotations

from bisect import bisect_left

import numpy as np


def heading_rotation(angle_rad: float, dims: int) -> np.ndarray:
    """Rotation about the vertical (the x-y plane) by ``angle_rad``, (dims, dims)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    rot = np.eye(dims)
    rot[:2, :2] = [[c, -s], [s, c]]
    return rot


class Leg:
    """A leg starting at ``t0``: believed and true positions at any later time."""

    __slots__ = ("t0", "p_true0", "p_bel0", "rot", "current", "velocity", "times", "disp",
                 "_rot_t", "_times_list", "_speed_bound")

    def __init__(self, t0: float, p_true0, p_bel0, rot: np.ndarray, current: np.ndarray,
                 velocity=None, times=None, disp=None):
        self.t0 = float(t0)
        self.p_true0 = np.asarray(p_true0, float)
        self.p_bel0 = np.asarray(p_bel0, float)
        self.rot = rot
        self._rot_t = rot.T
        self.current = current
        dims = self.p_bel0.shape[0]
        self.velocity = np.zeros(dims) if velocity is None else np.asarray(velocity, float)
        self.times = None if times is None else np.asarray(times, float)
        self._times_list = None if times is None else self.times.tolist()
        self.disp = None if disp is None else np.asarray(disp, float)
        self._speed_bound = None

    @property
    def speed_bound_mps(self) -> float:
        """An upper bound of the true speed on this leg (m/s, computed once): the largest
        believed speed (the straight leg's, or the manoeuvre's fastest node-to-node
        segment; the heading rotation keeps lengths) plus the current's."""
        if self._speed_bound is None:
            if self.times is None:
                u = float(np.sqrt(self.velocity @ self.velocity))
            else:
                dt = np.diff(self.times)
                step = np.sqrt((np.diff(self.disp, axis=0) ** 2).sum(axis=1))
                ok = dt > 0
                u = float(np.max(step[ok] / dt[ok])) if ok.any() else 0.0
            self._speed_bound = u + float(np.sqrt(np.sum(np.square(self.current))))
        return self._speed_bound

    @property
    def end_s(self) -> float:
        """When the planned path ends (t0 for a velocity leg, which never ends)."""
        return self.t0 if self.times is None else self.t0 + float(self.times[-1])

    def displacement(self, t) -> np.ndarray:
        """Believed displacement since ``t0`` at ``t`` (scalar -> (D,), array -> (n, D))."""
        if isinstance(t, float | int):  # NOTE: one time, plain floats (the same arithmetic)
            return self._displacement_scalar(float(t) - self.t0)
        tau = np.asarray(t, float) - self.t0
        if self.times is None:
            return tau[..., None] * self.velocity
        if tau.ndim == 0:  # NOTE: one time (channel ranges, monitor): no per-axis interp
            return self._displacement_at(float(tau))
        cols = [np.interp(tau, self.times, self.disp[:, i]) for i in range(self.disp.shape[1])]
        return np.stack(cols, axis=-1)

    def _displacement_scalar(self, tau: float) -> np.ndarray:
        if self.times is None:
            return tau * self.velocity
        return self._displacement_at(tau)

    def _displacement_at(self, tau: float) -> np.ndarray:
        times = self._times_list
        if tau <= times[0]:
            return self.disp[0]
        if tau >= times[-1]:
            return self.disp[-1]
        j = bisect_left(times, tau) - 1  # = np.searchsorted(times, tau) - 1
        w = (tau - times[j]) / (times[j + 1] - times[j])
        return self.disp[j] + w * (self.disp[j + 1] - self.disp[j])

    def both(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(believed, true) positions at ``t``, sharing one displacement computation."""
        if isinstance(t, float | int):  # NOTE: one time, plain floats (the same arithmetic)
            tau = float(t) - self.t0
            d = self._displacement_scalar(tau)
            return self.p_bel0 + d, self.p_true0 + d @ self._rot_t + tau * self.current
        tau = np.asarray(t, float) - self.t0
        d = self.displacement(t)
        return self.p_bel0 + d, self.p_true0 + d @ self._rot_t + tau[..., None] * self.current

    def believed(self, t) -> np.ndarray:
        return self.p_bel0 + self.displacement(t)

    def true(self, t) -> np.ndarray:
        if isinstance(t, float | int):
            tau = float(t) - self.t0
            return self.p_true0 + self._displacement_scalar(tau) @ self._rot_t \
                + tau * self.current
        tau = np.asarray(t, float) - self.t0
        return self.p_true0 + self.displacement(t) @ self._rot_t + tau[..., None] * self.current

    def remainder(self, t: float, p_true: np.ndarray, p_bel: np.ndarray, rot) -> Leg:
        """The rest of this leg's plan from ``t``, re-anchored at a new belief ``p_bel``."""
        if self.times is None:
            return Leg(t, p_true, p_bel, rot, self.current, velocity=self.velocity)
        tau = t - self.t0
        keep = self.times > tau
        times = np.concatenate([[0.0], self.times[keep] - tau])
        now = self.displacement(t)
        disp = np.vstack([np.zeros_like(now), self.disp[keep] - now])
        return Leg(t, p_true, p_bel, rot, self.current, times=times, disp=disp)
