"""First control histories for the SQP: where DPIP starts, in the order it tries them.

The thesis's first guess (VII.D: a full-speed turn towards the target's side) is the
one its tables count iterations from (``thesis_first_guess`` in :mod:`dpip`). Over the
whole distribution of cooperative steps (:mod:`steps`) two structured guesses start
closer to the optimum, because they already point the nose at the target:

* ``line_guess``: in the first half of the interval the heading and pitch rates are
  constant and bring the nose onto the straight line to the target (heading
  atan2(dy, dx), pitch -atan2(dz, horizontal distance); z is down); in the second half
  the pitch goes to the final pitch; the speed is the mean one, distance / tf.
* ``turn_fly_turn_guess``: the optimum's shape for a target behind or nearly vertical
  (Fig. 36's S): turn onto the line while crawling (first third, u3 = twice u3_min),
  fly it (middle third, u3 = distance / (tf/3)), pitch to the final pitch while
  crawling (last third); under a top speed the straight is lengthened to the time it
  needs at 90 % of it (a target near the edge of reach: the turns get shorter).

* ``circle_guess``: one full horizontal circle (u1 = 2 pi / tf) at a crawl, changing
  the pitch at a constant rate: it ends where it started, the shape of the optimum for
  a zero or nearly zero move (the vehicle cannot stop: u3 >= u3_min).

Measured (150 random steps of :mod:`steps`, DPIP from each guess alone, against the
multi-start IPOPT optimum): the line guess converged in 148 and reached the optimum in
147, the thesis's in 118 / 116, the full-speed turns u1 = +-1 in 84 / 72 and 74 / 65,
the pitch loops u2 = +-1 in 55 / 45 and 58 / 41 (docs/planning.md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


class LazyStarts(Sequence):
    """A tier of first guesses [(name, controls, multipliers or None), ...] built when
    first read: the planner's later tiers run only if every start before them failed
    (on the cooperative steps the library's tier converges on all but a few), so they
    are not built for every plan."""

    def __init__(self, build: Callable[[], list]):
        self._build, self._items = build, None

    def _starts(self) -> list:
        if self._items is None:
            self._items = self._build()
        return self._items

    def __len__(self) -> int:
        return len(self._starts())

    def __getitem__(self, i):
        return self._starts()[i]


def _aim(start, target):
    """(heading change, pitch of the line, distance) from start to target."""
    d = np.asarray(target[2:5], float) - np.asarray(start[2:5], float)
    horizontal = float(np.hypot(d[0], d[1]))
    dist = float(np.linalg.norm(d))
    heading = np.arctan2(d[1], d[0]) if horizontal > 1e-9 * max(dist, 1e-300) else start[0]
    turn = float((heading - start[0] + np.pi) % (2.0 * np.pi) - np.pi)
    climb = float(-np.arctan2(d[2], horizontal)) if dist > 0 else float(target[1])
    return turn, climb, dist


def _speed(value, lo, hi):
    return float(np.clip(value, 2.0 * lo[2], 0.9 * hi[2] if np.isfinite(hi[2]) else np.inf))


def line_guess(start, target, intervals: int, tf: float, lo, hi) -> np.ndarray:
    """Aim along the straight line in the first half, settle the pitch in the second."""
    turn, climb, dist = _aim(start, target)
    half = max(1, intervals // 2)
    t1, t2 = tf * half / intervals, tf * (intervals - half) / intervals
    U = np.zeros((intervals, 3))
    U[:half, 0] = turn / t1
    U[:half, 1] = (climb - start[1]) / t1
    if intervals > half:
        U[half:, 1] = (target[1] - climb) / t2
    U[:, 2] = _speed(dist / tf, lo, hi)
    return U


def turn_fly_turn_guess(start, target, intervals: int, tf: float, lo, hi) -> np.ndarray:
    """Turn onto the line while crawling, fly it, pitch to the final pitch crawling."""
    turn, climb, dist = _aim(start, target)
    h = tf / intervals
    a = max(1, intervals // 3)
    if np.isfinite(hi[2]) and intervals >= 3:
        # under a top speed the straight needs dist / (0.9 u_max) s: lengthen it (down
        # to one turning interval either side) when a third of tf is too short
        need = int(np.ceil(dist / (0.9 * hi[2] * h)))
        a = max(1, min(a, (intervals - need) // 2))
    b = max(a + 1, intervals - a) if intervals >= 3 else intervals
    U = np.zeros((intervals, 3))
    U[:a, 0] = turn / (a * h)
    U[:a, 1] = (climb - start[1]) / (a * h)
    if intervals > b:
        U[b:, 1] = (target[1] - climb) / ((intervals - b) * h)
    crawl = _speed(2.0 * lo[2], lo, hi)
    U[:, 2] = crawl
    fly = max(1, b - a)
    U[a:b, 2] = _speed((dist - crawl * (intervals - fly) * h) / (fly * h), lo, hi)
    return U


def circle_guess(start, target, intervals: int, tf: float, lo, hi) -> np.ndarray:
    """One full circle at a crawl, the pitch changed at a constant rate."""
    _, _, dist = _aim(start, target)
    U = np.zeros((intervals, 3))
    U[:, 0] = 2.0 * np.pi / tf
    U[:, 1] = (target[1] - start[1]) / tf
    U[:, 2] = _speed(max(2.0 * lo[2], dist / tf), lo, hi)
    return U
