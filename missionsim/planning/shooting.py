"""Costate shooting (thesis V.D): find the initial multipliers with a SciPy root finder.

The thesis ran Matlab's ``fsolve`` on the map ``p(0) -> q(tf) - q_target``, integrating
the Hamiltonian system (eqs. 5.33-5.36) with ``ode45`` over 1 s. Here the same map is
integrated with ``scipy.integrate.solve_ivp`` and solved with ``scipy.optimize.root``
(MINPACK's hybrid Powell method by default, the family of ``fsolve``'s dogleg solver).

Counting (a decision, see ``docs/variational.md``): ``iterations`` is the number of
evaluations of the shooting map, i.e. integrations of the Hamiltonian system, including
those the root finder spends on finite-difference Jacobians. That is what ``fsolve``
counts as ``funcCount`` and it is the unit of work; the root finder's own outer
iteration count (when it reports one) is kept in ``info["root_iterations"]``.

Shooting cannot impose ``u3 >= 0`` (V.E): backward motion is detected on a dense time grid
and reported in ``info`` and ``reason``. The vehicle's top speed (``u3_max``, on by default)
is kept by :mod:`missionsim.planning.speed`: a target farther than u3_max tf is reported
infeasible before any search, and a solution faster than u3_max anywhere on the dense grid
is not converged.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import root

from missionsim.planning import costate, speed
from missionsim.planning.base import Manoeuvre
from missionsim.rng import stream
from missionsim.vehicle.params import RANGER

GUESS_RULES = ("difference", "sign", "random")
ROOT_METHODS = ("hybr", "lm", "broyden1", "broyden2", "anderson", "krylov", "df-sane")


def difference_guess(start: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The difference rule, eq. 5.37: ``p(0) = q(tf) - q(t0)``."""
    return np.asarray(target, dtype=float) - np.asarray(start, dtype=float)


def sign_guess(start: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The sign rule of V.D.4: ``p_i(0) = +1, 0, -1`` as ``del q_i`` is >0, =0, <0."""
    return np.sign(difference_guess(start, target))


def random_guess(rng: np.random.Generator, low: float = 0.0, high: float = 1.0) -> np.ndarray:
    """Uniform random multipliers in ``[low, high)``; the thesis drew them in [0, 1] (V.D.3)."""
    return rng.uniform(low, high, size=costate.N_STATE)


class _BudgetSpent(Exception):
    """Raised inside the shooting map when the evaluation budget is used up."""


class ShootingMap:
    """``p(0) -> final residual`` with an evaluation budget and a per-evaluation history."""

    def __init__(self, start, target, tf, *, free_heading, R, max_evaluations, p_max):
        self.start, self.target, self.tf = start, target, float(tf)
        self.free_heading, self.R = free_heading, R
        self.max_evaluations, self.p_max = int(max_evaluations), float(p_max)
        self.evaluations = 0
        self.history: list[float] = []
        self.best_p: np.ndarray | None = None
        self.best_norm = np.inf

    def __call__(self, p: np.ndarray) -> np.ndarray:
        if self.evaluations >= self.max_evaluations:
            raise _BudgetSpent
        self.evaluations += 1
        p = np.asarray(p, dtype=float)
        if not np.all(np.isfinite(p)):
            self.history.append(np.inf)
            return np.full(costate.N_STATE, 1e6)
        # Keep the integration bounded: outside the ball |p| <= p_max evaluate at the
        # radial projection and add the excess, a continuous residual pointing back in.
        norm = float(np.linalg.norm(p))
        excess = np.zeros_like(p)
        if norm > self.p_max:
            excess = p - p * (self.p_max / norm)
            p = p - excess
        ext = costate.integrate(self.start, p, self.tf, R=self.R)
        res = costate.final_residual(ext.final[0], self.target, free_heading=self.free_heading)
        res = res + excess
        err = float(np.max(np.abs(res)))
        self.history.append(err)
        if err < self.best_norm:
            self.best_norm, self.best_p = err, p + excess
        return res


class ShootingPlanner:
    """Costate shooting planner (V.D), registered as ``"shooting"``.

    Options: ``guess`` ("difference" | "sign" | "random" | an explicit 5-vector),
    ``method`` (a ``scipy.optimize.root`` method), ``tol`` (largest final residual
    accepted), ``max_evaluations`` (budget of shooting-map evaluations), ``seed``/``run``
    (the random guesses' stream ``missionsim.rng.stream(seed, run, "shooting")``),
    ``random_range`` (interval of random guesses), ``free_heading`` (replace the final
    heading condition by ``p_alpha(tf) = 0``; the thesis's fsolve fixed all five final
    states), ``nodes`` (node times of the returned manoeuvre), ``R`` (control weights).
    ``max_iterations`` is accepted as another name for ``max_evaluations``. ``u3_max``:
    the vehicle's top speed (m/s, ``VehicleSpec.max_speed_mps`` by default; None: no
    bound, the thesis's own problem), see :mod:`missionsim.planning.speed`.
    """

    name = "shooting"

    def __init__(self, *, guess="difference", method: str = "hybr", tol: float = 1e-6,
                 max_evaluations: int = 1000, seed: int = 0, run: int = 0,
                 random_range: tuple[float, float] = (0.0, 1.0), free_heading: bool = False,
                 nodes: int = 25, R=None, p_max: float = 50.0,
                 rng: np.random.Generator | None = None, max_iterations: int | None = None,
                 u3_max: float | None = RANGER.max_speed_mps):
        if max_iterations is not None:  # the registry's common name for the work limit
            max_evaluations = max_iterations
        self.u3_max = speed.check_top_speed(u3_max)
        if isinstance(guess, str) and guess not in GUESS_RULES:
            raise ValueError(f"guess must be one of {GUESS_RULES} or a 5-vector, got {guess!r}")
        if method not in ROOT_METHODS:
            raise ValueError(f"method must be one of {ROOT_METHODS}, got {method!r}")
        if int(nodes) < 2 or int(max_evaluations) < 1:
            raise ValueError("nodes must be >= 2 and max_evaluations >= 1")
        self.guess, self.method, self.tol = guess, method, float(tol)
        self.max_evaluations, self.nodes = int(max_evaluations), int(nodes)
        self.random_range, self.free_heading = tuple(random_range), bool(free_heading)
        self.R, self.p_max = costate.weight_matrix(R), float(p_max)
        self.rng = rng if rng is not None else stream(seed, run, "shooting")

    def first_guess(self, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The initial multipliers from the configured rule."""
        if not isinstance(self.guess, str):
            return np.asarray(self.guess, dtype=float).reshape(costate.N_STATE)
        if self.guess == "difference":
            return difference_guess(start, target)
        if self.guess == "sign":
            return sign_guess(start, target)
        return random_guess(self.rng, *self.random_range)

    def plan(self, start, target, tf: float) -> Manoeuvre:
        """Solve the two-point boundary-value problem from ``start`` to ``target`` in ``tf``."""
        start, target, tf = costate.check_problem(start, target, tf)
        t0 = time.perf_counter()
        verdict = speed.unreachable(start, target, tf, self.u3_max)
        if verdict:
            return speed.infeasible_manoeuvre(start, tf, self.nodes, verdict, self.name,
                                              time.perf_counter() - t0)
        p_init = self.first_guess(start, target)
        fmap = ShootingMap(start, target, tf, free_heading=self.free_heading, R=self.R,
                           max_evaluations=self.max_evaluations, p_max=self.p_max)
        p_sol, root_iterations, message = self._solve(fmap, p_init)
        return self._manoeuvre(start, target, tf, p_init, p_sol, fmap, root_iterations,
                               message, time.perf_counter() - t0)

    def _solve(self, fmap: ShootingMap, p_init: np.ndarray):
        options = {"maxfev": self.max_evaluations} if self.method in ("hybr", "lm") else {}
        try:
            sol = root(fmap, p_init, method=self.method, options=options)
        except _BudgetSpent:
            return fmap.best_p, None, f"evaluation limit {self.max_evaluations} reached"
        nit = getattr(sol, "nit", None)
        p = np.asarray(sol.x, dtype=float)
        if fmap.best_p is not None and not np.all(np.isfinite(p)):
            p = fmap.best_p
        return p, (None if nit is None else int(nit)), str(sol.message)

    def _manoeuvre(self, start, target, tf, p_init, p_sol, fmap, root_iterations, message,
                   seconds) -> Manoeuvre:
        node_t = np.linspace(0.0, tf, self.nodes)
        dense_t = np.union1d(node_t, np.linspace(0.0, tf, 401))
        ext = costate.integrate(start, p_sol, tf, R=self.R, t_eval=dense_t)
        traj = ext.nodes[0]
        q, p = traj[:, : costate.N_STATE], traj[:, costate.N_STATE : 2 * costate.N_STATE]
        u = costate.optimal_control(q, p, np.linalg.inv(self.R))
        res = costate.final_residual(traj[-1], target, free_heading=self.free_heading)
        error = float(np.max(np.abs(res)))
        too_fast = speed.over_speed(u[:, 2], self.u3_max)
        converged = bool(np.isfinite(error) and error <= self.tol and not too_fast)
        min_u3 = float(np.min(u[:, 2]))
        backward = min_u3 < 0.0
        idx = np.searchsorted(dense_t, node_t)
        reason = _reason(converged, error, self.tol, message, backward, min_u3) + too_fast
        info = {
            "costates_initial": p_sol.tolist(),
            "costates_final": p[-1].tolist(),
            "first_guess": p_init.tolist(),
            "guess_rule": self.guess if isinstance(self.guess, str) else "given",
            "root_method": self.method,
            "root_iterations": root_iterations,
            "evaluations": fmap.evaluations,
            "history": list(fmap.history),
            "residual": res.tolist(),
            "min_u3": min_u3,
            "max_u3": float(np.max(u[:, 2])),
            "backward": backward,
            "backward_time_fraction": float(np.mean(u[:, 2] < 0.0)),
            "free_heading": self.free_heading,
            "solver_message": message,
        }
        return Manoeuvre(times=node_t, states=q[idx], controls=u[idx], cost=float(traj[-1, -1]),
                         iterations=fmap.evaluations, constraint_error=error,
                         converged=converged, reason=reason, method=self.name,
                         seconds=seconds, info=info)


def _reason(converged, error, tol, message, backward, min_u3) -> str:
    head = (f"converged: final error {error:.2e} <= {tol:.0e}" if converged
            else f"final error {error:.2e} <= {tol:.0e}" if error <= tol
            else f"not converged: final error {error:.2e} > {tol:.0e} ({message})")
    if backward:
        head += f"; backward motion (min u3 = {min_u3:.3f} m/s, shooting cannot forbid it)"
    return head
