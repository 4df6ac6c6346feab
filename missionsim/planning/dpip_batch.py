"""``plan_many``: K DPIP manoeuvres solved at once, vectorised over K.

The SQP of :meth:`missionsim.planning.dpip.DPIPPlanner.plan` (same problem, same exact
Lagrangian Hessian, same merit function, stopping test and first guesses), run in
lockstep on a batch of problems ("lanes"): every SQP iteration of every lane still
iterating is one pass of batched numpy over a leading lane axis, through the same
kernels as the single solve (``Discretisation.rollout``/``jacobians``/
``lagrangian_hessians`` and the ``banded.Layout`` maps, which take leading batch axes):

* the rollout, the Jacobians, the costates, the exact Lagrangian Hessians and the KKT
  errors of all lanes at once;
* the QP as the single solve's ``DPIPPlanner._qp_banded`` settles it: its active-set
  method (its working-set guess, block principal pivoting, the central-path refinement;
  ``dpip._active_set_qp``), each lane's whole solve one compiled loop
  (:mod:`missionsim.planning.lane_qp`) on its own band kernels
  (:mod:`missionsim.planning.band_stack`: Cholesky, banded LU, solves, inertia), in two
  stages, each with the planner's ``active_set_tries`` working sets:

  1. H positive definite (Cholesky): the QP is convex, its working sets need no
     further check;
  2. the others by the local active-set solve (``local_active_set``, the default): every
     held QP factorised by Cholesky or, where its H is not positive definite, by a
     banded LU, and its KKT inertia checked (Haynsworth; H's count from the
     single routine's block-pivot recursion, per lane), so an accepted step is a strict
     local minimiser of the QP, as in the single solve's local mode (the first QP of a
     start begins from the bounds its first guess lies within the planner's
     ``first_set_slack``, as in ``plan``; a QP the single solve finds convex on J's
     null space with an indefinite H takes the same working sets here, each passing
     its check);

  a QP neither stage settles goes, lane by lane, to the single solve's interior point
  from a zero Levenberg shift up its ladder (``DPIPPlanner._interior_ladder``, which
  ``_qp_banded`` runs after its active set);
* the line search on the l1 merit with the second-order correction: each backtracking
  round one batched rollout of the lanes still searching.

First guesses are the single solve's
(``DPIPPlanner._first_guesses``: the manoeuvre library's warm starts, then the multi-start
tiers) with the same rules (tiers, exploring tiers, ``explore_cut``, the stop on a
minimum already found, the retry of a library start that failed from its fitted
multipliers from the library's own while no start before it has converged, then the
converged library starts' twins from the library's multipliers (``twin_starts``, under
``neighbour_minima``; one round after the tier's retries, side by side), the restart
of a stalled start once a problem's tiers are done (``_restart_stalled``, the single
solve's routine, run for that problem alone), and the
dash exploration of a crawl-and-dash optimum, ``explore_dash``, each direction's chain
of shifted dashes one shift a round beside the other problems' starts,
``_dash_chains``): every start
of an exploring tier runs anyway, so they run side by side as lanes, and a start is
compared (cut, same-minimum stop) with the cheapest of its problem's starts before it
(``plan``'s order) converged so far, in earlier rounds or in this one as soon as it
converges (never with a later one, which ``plan`` runs after it), and then at each of
the iterations it has already run, as ``plan`` would have checked them (``_retro_stop``:
a start the rules would have stopped earlier stops now); the retries run in the
next round, from no incumbent, as ``plan`` runs them; a tier that stops at its first
converged start runs its starts one round each. One round, the next starts of every
problem that still needs one, is one batch.
Problems are grouped by their node count only: the steps of one instant have tf 1, 2
or 3 s (the integration-time rule), and lanes of every tf run in one lockstep, each
with its own interval h (the discretisation's compiled sweeps run each lane with its
own tf's interval and Simpson weights, all lanes in one compiled loop, ``_LaneKernels``;
``band_stack.LaneLayout`` maps the QPs with each lane's 1 / h).

**What it returns.** Every QP is settled as the single solve settles it, so a lane's
SQP path is ``plan``'s run of the same start, to the round-off of the band kernels (the
lanes' Cholesky and LU against LAPACK's banded routines): tested, the same shifts and
interior-point steps at every iteration on steps where the paths once parted, and on
fresh steps of the target distribution 0 of 1,500 differ in cost by more than 1e-6
relative (docs/planning.md). It is not bit-identical to ``plan``. (Until then the lanes
settled the QPs their active set did not by a Levenberg-shifted active set, which can
reach another local solution of a non-convex QP or another second-order correction,
and re-ran through the single solve every lane stopped where ``plan`` could go on.)
Each lane's arithmetic is its own (elementwise, or per-lane compiled kernels), so a
problem gets the same bits in any batch (tested), which keeps the mission's event log
the same planned in batches or one at a time.

The registry's ``dpip`` planner is :class:`BatchDPIPPlanner` (``plan`` as before, plus
``plan_many``), which the mission calls for the plans of one instant. For
``qp_solver="riccati"`` or ``active_set_tries=0`` there is no batched QP, and under
``shifted_retry="always"`` every start's SQP retries a cut step with a Levenberg shift,
which the lanes' line search does not: then the problems are solved one at a time by
:meth:`DPIPPlanner.plan`. (Under the default, ``"rescue"``, the retry runs only for a
problem no start solved, in ``_unsolved``, which plan_many shares with ``plan``.)

``Manoeuvre.seconds`` of a batched plan is the batch's wall time divided by the number of
problems (``info["batch_size"]``, ``info["batch_seconds"]``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from missionsim.jit import njit
from missionsim.planning import band_stack, banded, lane_qp
from missionsim.planning.discretise import TERMINAL_INDEX, _hessians, _sweep
from missionsim.planning.dpip import (
    LINE_SEARCH_CUTS,
    N_STATES,
    N_TERMINAL,
    DPIPPlanner,
    Fitted,
    _Bounds,
    _converged,
    _inside,
    _interior,
    _start_multipliers_many,
    dash_shifted,
    line_search_failure,
    twin_starts,
)
from missionsim.planning.dpip import _costates as _costates_one

TI = list(TERMINAL_INDEX)


@dataclass(frozen=True)
class _Incumbent:
    """The cheapest converged start of a problem so far (what ``explore_cut`` and the
    same-minimum stop compare with)."""

    cost: float
    controls: np.ndarray


class _Starts:
    """One problem's first guesses, run in the single solve's order: tier by tier;
    within a tier until one converges (all of it, if the tier explores); a later tier
    only if none of a tier converged; a library start that fails from its fitted
    multipliers while no start before it has converged once more from the library's
    (``DPIPPlanner.plan``)."""

    def __init__(self, i, start, target, disc, tiers, twins=False):
        self.i, self.start, self.target, self.disc, self.tiers = i, start, target, disc, tiers
        self.tried: list = []
        self.tier, self.pos, self.tier_converged = 0, 0, False
        self.retries: list = []      # (name, controls, multipliers) to run once more
        self.retry_of: dict = {}     # a retry's name -> the name of the start it repeats
        self.twins = twins           # ``neighbour_minima``: explore ``twin_starts``
        self.twin_names: set = set()  # the twins asked for (run after the tier's starts)

    def next(self) -> list:
        """The next (name, controls, multipliers, fresh) to run, [] when done: the
        retries the last round asked for (``fresh``: from no incumbent, as ``plan``
        runs them), else the rest of the tier at once if it explores (every start of it
        runs anyway; they run side by side as lanes, each stopped early against the
        cheapest one converged so far before it, ``_solve_lanes``), else its next start."""
        if self.retries:
            out, self.retries = self.retries, []
            return [(name, guess, nu, True) for name, guess, nu in out]
        while self.tier < len(self.tiers):
            starts, explore = self.tiers[self.tier]
            if self.pos < len(starts) and not (self.tier_converged and not explore):
                todo = list(starts[self.pos:]) if explore else [starts[self.pos]]
                return [(name, guess, nu, False) for name, guess, nu in todo]
            if explore and self.twins and self.pos >= len(starts):
                # plan's twins after an exploring tier, side by side, against the tier's
                # cheapest converged start (none are asked for twice: they are in tried)
                todo = [t for t in twin_starts(starts, self.tried)
                        if t[0] not in self.twin_names]
                if todo:
                    self.twin_names.update(t[0] for t in todo)
                    return [(name, guess, nu, False) for name, guess, nu in todo]
            if self.tier_converged:
                return []
            self.tier, self.pos = self.tier + 1, 0
        return []

    def record(self, name, manoeuvre) -> None:
        if name in self.twin_names:
            self.tried.append((name, manoeuvre))
            return
        if name in self.retry_of:   # listed right after the start it repeats, as plan's
            k = [n for n, _ in self.tried].index(self.retry_of.pop(name))
            self.tried.insert(k + 1, (name, manoeuvre))
            self.tier_converged |= manoeuvre.converged
            return
        _, guess, nu0 = self.tiers[self.tier][0][self.pos]
        if not manoeuvre.converged and isinstance(nu0, Fitted) and nu0.fallback is not None \
                and not any(r.converged for _, r in self.tried):
            again = f"{name} (library multipliers)"
            self.retries.append((again, guess, nu0.fallback))
            self.retry_of[again] = name
        self.tried.append((name, manoeuvre))
        self.pos += 1
        self.tier_converged |= manoeuvre.converged


class _DashChain:
    """One direction of a problem's dash exploration (``DPIPPlanner._explore_dash``):
    shift by shift, on while each shift finds a cheaper minimum than the last."""

    def __init__(self, it: _Starts, k: int, direction: int, best):
        self.it, self.k, self.direction, self.base = it, k, direction, best
        self.shift, self.stopped = direction, False
        self.tried: list = []
        self.half = len(best.controls) // 2

    def going(self) -> bool:
        return not self.stopped and abs(self.shift) < self.half

    def name(self) -> str:
        return f"dash shifted {self.shift:+d}"

    def lane(self, lo, hi) -> tuple:
        """The next shift as a lane of ``_solve_lanes`` (family: the problem and k)."""
        return (self.it, self.name(),
                _interior(dash_shifted(self.base.controls, self.direction), lo, hi),
                self.base, np.array(self.base.info["nu"]), (id(self.it), self.k))

    def record(self, manoeuvre) -> None:
        self.tried.append((self.name(), manoeuvre))
        if manoeuvre.converged and manoeuvre.cost < self.base.cost:
            self.base, self.shift = manoeuvre, self.shift + self.direction
        else:
            self.stopped = True


# ---- batched pieces of the SQP ------------------------------------------------------
@njit
def _costates(A: np.ndarray, lam_final: np.ndarray) -> np.ndarray:
    """The single solve's compiled adjoint (``dpip._costates``) on each lane: A (L, M, 5,
    5), lam_final (L, 5) -> (L, M+1, 5)."""
    L, m = A.shape[0], A.shape[1]
    lam = np.empty((L, m + 1, N_STATES))
    for k in range(L):
        lam[k] = _costates_one(A[k], lam_final[k])
    return lam


@njit
def _sweep_lanes(start, controls, h, tau, w, wtau, jacobians):
    """``discretise._sweep`` with each lane's own interval: lane k by the kernel on its
    own (h[k] and its Simpson nodes and weights tau[k], w[k], wtau[k]), the same
    arithmetic as its ``Discretisation``'s, in one compiled loop over the lanes."""
    L, M = controls.shape[0], controls.shape[1]
    size = M if jacobians else 0
    X = np.empty((L, M + 1, 5))
    A = np.empty((L, size, 5, 5))
    B = np.empty((L, size, 5, 3))
    for k in range(L):
        x, a, b = _sweep(start[k:k + 1], controls[k:k + 1], h[k], tau[k], w[k], wtau[k],
                         jacobians)
        X[k] = x[0]
        if jacobians:
            A[k] = a[0]
            B[k] = b[0]
    return X, A, B


@njit
def _hessians_lanes(states, controls, lam_next, tau, w, wtau, wtau2):
    """``discretise._hessians`` with each lane's own Simpson nodes and weights."""
    L, M = controls.shape[0], controls.shape[1]
    H = np.empty((L, M, 8, 8))
    for k in range(L):
        H[k] = _hessians(states[k:k + 1], controls[k:k + 1], lam_next[k:k + 1], tau[k], w[k],
                         wtau[k], wtau2[k])[0]
    return H


class _LaneKernels:
    """The discretisation kernels for lanes of one node count but several tf: each lane
    by its own tf's interval and Simpson weights (``Discretisation``'s, the same
    arithmetic per lane as alone), all lanes of a call in one compiled loop."""

    def __init__(self, discs):
        self.h = np.array([dc.h for dc in discs], float)

        def stack(name):   # (lanes, Simpson points); (0, 1) for no lanes
            rows = [getattr(dc, name) for dc in discs]
            return np.array(rows, float) if rows else np.zeros((0, 1))

        self.tau, self.w = stack("_tau"), stack("_w")
        self.wtau, self.wtau2 = stack("_wtau"), stack("_wtau2")

    def rollout(self, rows, start, U):
        return _sweep_lanes(np.ascontiguousarray(start, float), np.ascontiguousarray(U, float),
                            self.h[rows], self.tau[rows], self.w[rows], self.wtau[rows],
                            False)[0]

    def jacobians(self, rows, start, U):
        return _sweep_lanes(np.ascontiguousarray(start, float), np.ascontiguousarray(U, float),
                            self.h[rows], self.tau[rows], self.w[rows], self.wtau[rows], True)

    def hessians(self, rows, X, U, lam):
        return _hessians_lanes(np.ascontiguousarray(X, float), np.ascontiguousarray(U, float),
                               np.ascontiguousarray(lam, float), self.tau[rows],
                               self.w[rows], self.wtau[rows], self.wtau2[rows])


def _cost(h, U: np.ndarray, R: np.ndarray) -> np.ndarray:
    return h * np.einsum("lki,ij,lkj->l", U, R, U)


class _LaneBounds:
    """``dpip._Bounds`` over lanes: slacks (L, nb) and the scatter to (L, 3M)."""

    def __init__(self, bounds: _Bounds):
        self.b = bounds

    def slack(self, U: np.ndarray) -> np.ndarray:
        return self.b.sgn * (U.reshape(len(U), -1)[:, self.b.idx] - self.b.c)

    def scatter(self, w: np.ndarray) -> np.ndarray:
        return np.array([self.b.scatter(row) for row in w]).reshape(len(w), self.b.n)


def _kkt_errors(h, X, U, A, B, R, nu, goal, lb: _LaneBounds, z) -> list[dict]:
    """``dpip._kkt_errors`` for lanes (intervals ``h`` (L,))."""
    lam = _costates(A, nu @ _PSI)
    stat = (2.0 * h)[:, None, None] * U @ R.T + np.einsum("lkia,lki->lka", B, lam[:, 1:])
    comp = np.zeros(len(U))
    if lb.b.size:
        stat = stat - lb.scatter(lb.b.sgn * z).reshape(U.shape)
        comp = np.max(np.abs(lb.slack(U) * z), axis=1)
    feas = np.max(np.abs(X[:, -1, TI] - goal), axis=1)
    st = np.max(np.abs(stat), axis=(1, 2)) / h
    return [{"stationarity": float(a), "feasibility": float(b), "complementarity": float(c)}
            for a, b, c in zip(st, feas, comp / h, strict=True)]


_PSI = np.zeros((N_TERMINAL, N_STATES))
_PSI[np.arange(N_TERMINAL), TERMINAL_INDEX] = 1.0


class _QPs:
    """The QPs of one SQP iteration of n lanes: steps, multipliers, outcome, and how to
    solve a correction (batched factors, or the single solve's ``_QPResult``)."""

    def __init__(self, n: int, M: int, nb: int):
        self.d = np.zeros((n, M, 3))
        self.nu = np.zeros((n, N_TERMINAL))
        self.z = np.zeros((n, nb))
        self.active = np.zeros((n, nb), bool)
        self.ok = np.zeros(n, bool)
        self.iterations = np.zeros(n, int)
        self.shift = np.zeros(n)
        self.reason = [""] * n
        self.batched = np.zeros(n, bool)     # settled by a batched solve
        self.single: dict = {}               # lane -> dpip._QPResult
        # a batched QP's factors for its correction step: H^-1 J' and S^-1 (held QP)
        self.YJ = np.zeros((n, 3 * M, N_TERMINAL))
        self.S_inv = np.zeros((n, N_TERMINAL, N_TERMINAL))


def _active_set(planner, layout, ab, J, grad, U, lb: _LaneBounds, psi, z, has_z, guess,
                mu_target, qps: _QPs, lanes: np.ndarray, local: bool = False) -> np.ndarray:
    """``dpip._active_set_qp`` for the lanes ``lanes`` (rows of the per-QP arrays), each
    lane's whole solve one compiled loop (``lane_qp.active_set``); settled lanes are
    filled in ``qps``. Returns, per lane of ``lanes``, whether its QP is convex on J's
    null space (the KKT inertia at a zero barrier; all False when ``local``, where it
    is not checked).

    (0) unless ``local``: the whole QP convex (H positive definite); only those lanes go
    on. Then up to ``active_set_tries`` working sets, each one factorisation (Cholesky,
    or LU where the held QP's H is not positive definite) of the QP with the working
    set's u3 held at its bounds plus the central-path slack, verified by strict
    feasibility of the other bounds and positive multipliers of the held ones, and
    re-solved once with the refined slacks. ``local`` (the QP is not convex on J's null
    space): every held QP's KKT inertia is checked, so an accepted point is a strict
    local minimiser of the QP (as the single solve's local mode); once a working set's
    inertia is right, so is any superset's (its held rows' null space lies in the
    certified one's, unless they lose rank, which the factor's singular S flags), and
    its count is skipped.
    """
    lanes = np.asarray(lanes, np.int64)
    if not lanes.size:
        return np.zeros(0, bool)
    bounds = lb.b
    before = qps.batched.copy()
    convex = lane_qp.active_set(
        np.ascontiguousarray(ab), np.ascontiguousarray(J), layout.gradient(grad), psi,
        np.ascontiguousarray(U.reshape(len(U), -1)), bounds.idx.astype(np.int64),
        bounds.sgn, bounds.c, np.where(has_z[:, None], z, 0.0), mu_target, layout.inv_h,
        np.ascontiguousarray(guess), lanes, local,
        planner.active_set_tries, False, qps.d, qps.nu, qps.z,
        qps.active, qps.batched, qps.YJ, qps.S_inv)
    for lane in np.flatnonzero(qps.batched & ~before):
        qps.ok[lane], qps.iterations[lane], qps.reason[lane] = True, 1, "active set"
    return convex


def _corrections(layout, qps: _QPs, rows, psi_try):
    """Second-order correction steps e (len(rows), M, 3) of the lanes ``rows`` (NaN
    where none can be solved), as ``DPIPPlanner._correction`` solves them: the step's
    QP once more with its last factorisation (the held variables at zero) and the
    rollout's terminal residual. For a batched QP that is v = -H^-1 J' S^-1 psi (the
    zero gradient's H^-1 g is zero)."""
    M = layout.M
    rows = np.asarray(rows, int)
    e = np.full((len(rows), M, 3), np.nan)
    k = np.flatnonzero(qps.batched[rows])
    if k.size:
        r = rows[k]
        nu = np.einsum("kab,kb->ka", qps.S_inv[r], psi_try[k])
        v = -np.einsum("kia,ka->ki", qps.YJ[r], nu)
        e[k] = layout.rows(r).controls(v)
    for k, r in enumerate(rows):
        qp = qps.single.get(r)
        if qp is None or qp.kkt is None or qp.factor is None:
            continue
        try:
            e[k], _ = qp.kkt.solve(qp.factor, np.zeros((M, 3)), psi_try[k])
        except np.linalg.LinAlgError:
            continue
    return e


class BatchDPIPPlanner(DPIPPlanner):
    """The DPIP planner (``mission.planner: dpip``) with ``plan_many``: ``plan`` is
    :meth:`DPIPPlanner.plan`, ``plan_many`` solves K problems at once (module docstring)."""

    def plan_many(self, problems) -> list:
        """Plan every (start, target, tf) of ``problems`` at once.

        Returns the manoeuvres in the order of ``problems``; each is what
        ``self.plan(start, target, tf)`` returns up to the SQP paths' differences (module
        docstring: not bit for bit); ``seconds`` is the batch's wall time over K.
        """
        problems = list(problems)
        if not problems:
            return []
        if self.qp_solver != "banded" or self.active_set_tries < 1 or (
                self.poor_step is not None and self.shifted_retry == "always"):
            # no batched QP; or the shifted retry in every start's SQP (the lanes' line
            # search has none): one at a time, by plan
            return [self.plan(*p) for p in problems]
        t0 = time.perf_counter()
        lo, hi = self._bounds()
        out: list = [None] * len(problems)
        items = []
        for i, (start, target, _, disc, tiers, verdict) in enumerate(
                self.set_up(problems, lo, hi)):
            if verdict:
                out[i] = self._result(disc, start, target,
                                      _interior(tiers[0][0][0][1], lo, hi), 0, False,
                                      verdict, t0, {"infeasible": True}, lo, hi)
                continue
            items.append(_Starts(i, start, target, disc, tiers, self.neighbour_minima))
        chains: dict = {}   # id(problem) -> its dash chains, made when its tiers are done
        while True:
            groups: dict = {}
            for it in items:
                done = [r for _, r in it.tried if r.converged]
                best_so_far = min(done, key=lambda r: r.cost) if done else None
                todo = it.next()
                for name, guess, nu0, fresh in todo:
                    groups.setdefault(it.disc.nodes, []).append(
                        (it, name, _interior(guess, lo, hi), None if fresh else best_so_far,
                         nu0, id(it)))
                if todo:
                    continue
                if id(it) not in chains:   # the tiers done: plan's stalled restarts, then dash
                    self._restart_stalled(it.disc, it.start, it.target, lo, hi, t0, it.tried)
                    done = [r for _, r in it.tried if r.converged]
                    best_so_far = min(done, key=lambda r: r.cost) if done else None
                    chains[id(it)] = self._dash_chains(it, best_so_far, lo) \
                        if self.explore_dash else []
                for c in chains[id(it)]:
                    if c.going():
                        groups.setdefault(it.disc.nodes, []).append(c.lane(lo, hi))
            if not groups:
                break
            for lanes in groups.values():
                results = self._solve_lanes(lanes, lo, hi, t0)
                for (it, name, _, _, _, family), m in zip(lanes, results, strict=True):
                    if isinstance(family, tuple):
                        chains[id(it)][family[1]].record(m)
                    else:
                        it.record(name, m)
        for it in items:   # the dash tries after the tiers', direction by direction
            for c in chains.get(id(it), ()):
                it.tried.extend(c.tried)
        wall = time.perf_counter() - t0
        per = wall / len(problems)
        for it in items:
            tried = it.tried
            converged = [(n, r) for n, r in tried if r.converged]
            name, best = min(converged, key=lambda nr: nr[1].cost) if converged else tried[0]
            best.info.update(starts=len(tried), start=name,
                             total_iterations=int(sum(r.iterations for _, r in tried)))
            if not best.converged:  # the single solve's answer (phase 1: ``_unsolved``)
                best = self._unsolved(it.disc, it.start, it.target, it.tiers, tried, lo, hi,
                                      t0)
            out[it.i] = best
        return [replace(m, seconds=per, info={**m.info, "batch_size": len(problems),
                                              "batch_seconds": wall}) for m in out]

    def _dash_chains(self, it, best, lo) -> list:
        """``DPIPPlanner._explore_dash`` for a problem whose tiers are done (``best``: its
        cheapest converged start, or None): one chain a direction (each shift from the
        last one that found a cheaper minimum, against it as the incumbent). The chains
        run one shift a round, as lanes beside every other problem's starts and shifts;
        a direction's chain never sees another's result (``plan`` runs them from the
        same manoeuvre), so each is its own family of lanes."""
        if best is None:
            return []
        return [_DashChain(it, k, direction, best)
                for k, direction in enumerate(self._dash_directions(it.disc, it.start, lo,
                                                                    best))]

    def _solve_lanes(self, lanes, lo, hi, t0) -> list:
        """``DPIPPlanner._solve`` for every lane of one group (the same nodes, any tf), in
        lockstep: the rollouts, Jacobians and Hessians with each lane's own tf, the
        rest with each lane's own interval h (:class:`_LaneKernels`,
        ``band_stack.LaneLayout``)."""
        discs = [ln[0].disc for ln in lanes]
        L, M = len(lanes), discs[0].intervals
        kern = _LaneKernels(discs)
        h = np.array([dc.h for dc in discs])
        R = self._weight()
        start = np.array([ln[0].start for ln in lanes])
        target = np.array([ln[0].target for ln in lanes])
        U = np.array([ln[2] for ln in lanes])
        incumbent = [ln[3] for ln in lanes]
        siblings: dict = {}     # the lanes of one family (a problem's exploring starts)
        for k, ln in enumerate(lanes):
            siblings.setdefault(ln[5], []).append(k)
        # the iterations of a lane with an earlier sibling, which ``plan`` runs after
        # that sibling: checked by the exploring rules once the sibling converges
        watch = np.array([siblings[ln[5]][0] < k for k, ln in enumerate(lanes)], bool)
        past: list[list] = [[] for _ in range(L)]
        goal = target[:, TI]
        lb = _LaneBounds(_Bounds.of(lo, hi, M))
        nb = lb.b.size
        nu = np.zeros((L, N_TERMINAL))
        z = np.zeros((L, nb))
        has_z = np.zeros(L, bool)
        active = np.zeros((L, nb), bool)
        has_active = np.zeros(L, bool)
        if nb and self.first_set_slack is not None:
            # the first QP's working set, as the single solve's: the bounds the first
            # guess lies within ``first_set_slack`` of (the library's optima of short
            # turning steps crawl at u3_min over most intervals, which block principal
            # pivoting does not reach from an empty set in a few tries; a guess is only
            # a starting set, verified as any working set is)
            active[:], has_active[:] = lb.slack(U) <= self.first_set_slack, True
        rho = np.ones(L)
        inner = np.zeros(L, int)
        backtracks = np.zeros(L, int)
        regularised = np.zeros(L, int)
        corrections = np.zeros(L, int)
        shortcuts = np.zeros(L, int)
        history: list[list] = [[] for _ in range(L)]
        reason = [""] * L
        converged = np.zeros(L, bool)
        its = np.zeros(L, int)
        kkt: list[dict] = [{} for _ in range(L)]
        X, A, B = kern.jacobians(np.arange(L), start, U)
        nu[:] = _start_multipliers_many(
            [ln[4] for ln in lanes], self.multiplier_guess, start, target, A, B,
            np.array([2.0 * h[k] * U[k] @ R.T for k in range(L)]).reshape(U.shape))
        layout = band_stack.LaneLayout(self._layout(discs[0]), h)
        stopped = np.zeros(L, bool)
        for it in range(1, self.max_iterations + 1):
            running = np.flatnonzero(~stopped)
            if not running.size:
                break
            r = running
            its[r] = it
            Ur, Xr, Ar, Br = U[r], X[r], A[r], B[r]
            psi = Xr[:, -1, TI] - goal[r]
            lam = _costates(Ar, nu[r] @ _PSI)
            Hst = kern.hessians(r, Xr, Ur, lam[:, 1:])
            hr = (2.0 * h[r])[:, None, None]
            Hst[..., 5:, 5:] += hr[..., None] * R
            grad = hr * Ur @ R.T
            lay_r = layout.rows(r)
            qps = self._lane_qps(lay_r, [discs[k] for k in r], Hst, Ar, Br, grad, Ur, lb, psi,
                                 z[r], has_z[r], active[r], has_active[r])
            regularised[r] += qps.shift > 0
            inner[r] += qps.iterations
            shortcuts[r] += np.array([s == "active set" for s in qps.reason], int)
            for k in np.flatnonzero(~qps.ok):
                reason[r[k]] = f"QP subproblem failed at SQP iteration {it}: {qps.reason[k]}"
                stopped[r[k]] = True
            q = np.flatnonzero(qps.ok)            # rows of the lanes with a QP step
            if not q.size:
                continue
            lanes_q = r[q]
            d = qps.d[q]
            rho[lanes_q] = np.maximum(rho[lanes_q], 1.5 * np.max(np.abs(qps.nu[q]), axis=1) + 1e-6)
            abs_psi = np.abs(psi[q]).sum(axis=1)
            merit0 = _cost(h[lanes_q], U[lanes_q], R) + rho[lanes_q] * abs_psi
            slope = np.sum(grad[q] * d, axis=(1, 2)) - rho[lanes_q] * abs_psi
            step = np.ones(len(q))
            U_new = np.full((len(q), M, 3), np.nan)
            accepted = np.zeros(len(q), bool)
            for ls in range(LINE_SEARCH_CUTS + 1):
                s = np.flatnonzero(~accepted)
                if not s.size:
                    break
                lanes_s = lanes_q[s]
                U_try = U[lanes_s] + step[s, None, None] * d[s]
                X_try = kern.rollout(lanes_s, start[lanes_s], U_try)
                psi_try = X_try[:, -1, TI] - goal[lanes_s]
                merit = _cost(h[lanes_s], U_try, R) + rho[lanes_s] * \
                    np.abs(psi_try).sum(axis=1)
                if ls == 0 and self.second_order_correction:
                    e = _corrections(lay_r, qps, q[s], psi_try)
                    U_soc = U_try + e
                    ok = np.isfinite(U_soc).all(axis=(1, 2)) & (U_soc > lo).all(axis=(1, 2)) & \
                        (U_soc < hi).all(axis=(1, 2))
                    if ok.any():
                        k_ok = np.flatnonzero(ok)
                        X_soc = kern.rollout(lanes_s[k_ok], start[lanes_s[k_ok]],
                                             U_soc[k_ok])
                        psi_soc = X_soc[:, -1, TI] - goal[lanes_s[k_ok]]
                        merit_soc = _cost(h[lanes_s[k_ok]], U_soc[k_ok], R) + \
                            rho[lanes_s[k_ok]] * \
                            np.abs(psi_soc).sum(axis=1)
                        better = merit_soc < merit[k_ok]
                        take = k_ok[better]
                        U_try[take] = U_soc[take]
                        merit[take] = merit_soc[better]
                        corrections[lanes_s[take]] += 1
                m0 = merit0[s]
                good = merit <= m0 + 1e-4 * step[s] * np.minimum(slope[s], 0.0) + 1e-13 * np.abs(m0)
                U_new[s[good]] = U_try[good]
                accepted[s[good]] = True
                step[s[~good]] *= 0.5
                backtracks[lanes_s[~good]] += 1
            for k in np.flatnonzero(~accepted):
                reason[lanes_q[k]] = line_search_failure(it)
                stopped[lanes_q[k]] = True
            a = np.flatnonzero(accepted)
            if not a.size:
                continue
            la, qa = lanes_q[a], q[a]
            # as the single solve: an ulp outside a bound (rounding) is moved back inside
            U[la] = _inside(U_new[a], lo, hi)
            active[la], has_active[la] = qps.active[qa], True
            st = step[a]
            nu[la] = nu[la] + st[:, None] * (qps.nu[qa] - nu[la])
            z[la] = np.where(has_z[la, None], z[la] + st[:, None] * (qps.z[qa] - z[la]),
                             qps.z[qa])
            has_z[la] = True
            X[la], A[la], B[la] = kern.jacobians(la, start[la], U[la])
            errs = _kkt_errors(h[la], X[la], U[la], A[la], B[la], R, nu[la], goal[la], lb,
                               z[la])
            costs = _cost(h[la], U[la], R)
            dmax = np.max(np.abs(d[a]), axis=(1, 2))
            for k, lane in enumerate(la):
                kk = kkt[lane] = errs[k]
                history[lane].append({"step": float(st[k]), "inner": int(qps.iterations[qa[k]]),
                                      "penalty": 0.0, "shift": float(qps.shift[qa[k]]),
                                      "d_max": float(dmax[k]), "kkt": max(kk.values()),
                                      "cost": float(costs[k]), **kk})
                if watch[lane]:
                    past[lane].append((it, float(costs[k]), kk, U[lane].copy()))
                if _converged(kk, self.tol, self.constraint_tol):
                    converged[lane] = stopped[lane] = True
                    reason[lane] = (
                        f"converged: stationarity {kk['stationarity']:.1e}, "
                        f"complementarity {kk['complementarity']:.1e} <= tol {self.tol:g}; "
                        f"final-constraint error {kk['feasibility']:.1e} <= "
                        f"{self.constraint_tol:g}")
                    # the incumbent of the starts after it (plan runs them after it; the
                    # ones before it ran from no incumbent or an earlier one)
                    found = _Incumbent(float(costs[k]), U[lane].copy())
                    for sib in siblings[lanes[lane][5]]:
                        if sib > lane and (incumbent[sib] is None
                                           or found.cost < incumbent[sib].cost):
                            incumbent[sib] = found
                            if not stopped[sib] and self._retro_stop(sib, past[sib], found,
                                                                     reason, it):
                                stopped[sib] = True
                elif incumbent[lane] is not None:   # the single solve's rules
                    why = self._explore_stop(it, history[lane][-1]["cost"], kk, U[lane],
                                             incumbent[lane])
                    if why:
                        stopped[lane], reason[lane] = True, why
        infos = []
        for k in range(L):
            if not stopped[k]:
                kk = kkt[k]
                reason[k] = (f"iteration limit {self.max_iterations} reached: KKT error "
                             f"{max(kk.values()) if kk else float('nan'):.2e}")
            infos.append({"inner_iterations": int(inner[k]), "backtracks": int(backtracks[k]),
                          "second_order_corrections": int(corrections[k]),
                          "active_set_qps": int(shortcuts[k]),
                          "regularised_iterations": int(regularised[k]),
                          "nu": nu[k].tolist(),
                          "kkt": {kk: float(v) for kk, v in kkt[k].items()},
                          "merit_rho": float(rho[k]), "terminal_penalty": 0.0,
                          "history": history[k]})
        # X[k] is the rollout of U[k], bit for bit (``Discretisation.jacobians``)
        return self.results(discs, start, target, U, its, converged, reason, t0, infos, lo,
                            hi, X)

    def _retro_stop(self, lane, past, incumbent, reason, now) -> bool:
        """Whether ``plan`` would have stopped ``lane`` at an iteration it has run
        already: ``plan`` runs a start after the earlier ones of its tier, so it checks
        each of its iterations against the cheapest of them converged; here they run side
        by side, and an earlier sibling that converges only at iteration ``now`` becomes
        the incumbent then. So its iterations so far (``past``: iteration, cost,
        KKT errors, controls) are checked against it
        (``DPIPPlanner._explore_stop``), and the lane stops now if one of them fails
        (the reason says at which iteration ``plan`` would have stopped it)."""
        for it, cost, kkt, U in past:
            why = self._explore_stop(it, cost, kkt, U, incumbent)
            if why:
                reason[lane] = f"{why}; found at iteration {now}, when an earlier start converged"
                return True
        return False

    def _lane_qps(self, layout, discs, Hst, A, B, grad, U, lb, psi, z, has_z, guess,
                  has_guess) -> _QPs:
        """The QPs of the lanes (their per-lane state given), each settled as
        ``DPIPPlanner._qp_banded`` settles it (``guess``: the working-set guesses): the
        active set where the whole QP is convex (stage 1), else the local
        active set (stage 2), each with the single solve's ``active_set_tries`` working
        sets, in compiled loops over the lanes; a QP neither settles goes, lane by
        lane, to the single solve's interior point from a zero Levenberg shift up its
        ladder (``DPIPPlanner._interior_ladder``). So a lane's QP step is ``plan``'s
        (to the round-off of the band kernels), and the SQP paths agree."""
        n, M = U.shape[:2]
        qps = _QPs(n, M, lb.b.size)
        convex = np.zeros(n, bool)
        if not lb.b.size or lb.b.u3_only:
            mu_target = 0.1 * self.constraint_tol * layout.h
            E = layout.stage_blocks(Hst[:, :, list(banded.REDUCED)][:, :, :, list(banded.REDUCED)])
            J = layout.constraint_rows(A, B)
            ab = band_stack.bands(layout, E)
            work = np.where(has_guess[:, None], guess, False)
            args = (J, grad, U, lb, psi, z, has_z, work, mu_target, qps)
            convex = _active_set(self, layout, ab, *args, lanes=np.arange(n))
            rest = np.flatnonzero(~qps.batched & ~convex)
            if rest.size and self.local_active_set:
                _active_set(self, layout, ab, *args, lanes=rest, local=True)
        for r in np.flatnonzero(~qps.batched):   # the single solve's interior point
            z_r = z[r] if has_z[r] else None
            if not lb.b.size or lb.b.u3_only:
                qp, shift = self._interior_ladder(
                    self._layout(discs[r]), ab[r], J[r], grad[r], U[r], lb.b, psi[r], z_r,
                    discs[r].h, bool(convex[r]))
            else:
                qp, shift = self._qp_banded(discs[r], Hst[r], A[r], B[r], grad[r], U[r], lb.b,
                                            psi[r], z_r, guess[r] if has_guess[r] else None)
            qps.single[r] = qp
            qps.d[r], qps.nu[r], qps.ok[r] = qp.d, qp.nu, qp.ok
            qps.iterations[r], qps.shift[r], qps.reason[r] = qp.iterations, shift, qp.reason
            if qp.z is not None:
                qps.z[r] = qp.z
            if qp.active is not None:
                qps.active[r] = qp.active
        return qps
