"""Genetic algorithm over the initial costates (thesis chapter VI, section E).

Each individual is the five initial multipliers ``p(0)`` (thesis sign, see
:mod:`missionsim.planning.costate`) as five 21-bit binary genes mapped linearly onto
[-4, 4] (VI.E.1). Its raw objective is the summed absolute final-state error after
integrating the Hamiltonian system over ``tf`` (VI.E.3); the fitness is eq. 6.5. Each
generation selects two parents by stochastic universal sampling (VI.C.4), makes two
children by multi-point crossover (VI.C.5a), mutates every ``mutation_interval``
generations (VI.E.5: an individual mutates with probability ``mutation_rate`` and then
has one bit flipped in every gene), and reinserts elitistically (VI.E.6). It stops when
the combined error reaches ``target_error`` (0.1 in the thesis), when the population has
collapsed onto one point, or at ``max_generations``. The vehicle's top speed
(``u3_max``, on by default) is kept by :mod:`missionsim.planning.speed`: a target farther
than u3_max tf is reported infeasible before the search, and a best individual faster
than u3_max anywhere on a dense time grid is not reported solved.

The operators are small functions of arrays and a ``numpy.random.Generator`` so each can
be tested alone. No GA library is used: DEAP and PyGAD offer SUS and bit-flip mutation
but neither has the thesis's p-point crossover or its "one bit in every gene" mutation,
and DEAP draws from Python's global ``random`` state (see ``docs/variational.md``).
"""

from __future__ import annotations

import time

import numpy as np

from missionsim.planning import costate, speed
from missionsim.planning.base import Manoeuvre
from missionsim.rng import stream
from missionsim.vehicle.params import RANGER

N_GENES = costate.N_STATE
GENE_BITS = 21
GENE_RANGE = (-4.0, 4.0)


# ---------------------------------------------------------------- representation (VI.E.1)
def decode(chromosomes: np.ndarray, bits: int = GENE_BITS, low: float = GENE_RANGE[0],
           high: float = GENE_RANGE[1]) -> np.ndarray:
    """Binary chromosomes (n, genes*bits), most significant bit first -> values (n, genes)."""
    chrom = np.atleast_2d(np.asarray(chromosomes, dtype=np.int64))
    n, length = chrom.shape
    weights = 1 << np.arange(bits - 1, -1, -1, dtype=np.int64)
    levels = chrom.reshape(n, length // bits, bits) @ weights
    return low + (high - low) * levels / float((1 << bits) - 1)


def encode(values: np.ndarray, bits: int = GENE_BITS, low: float = GENE_RANGE[0],
           high: float = GENE_RANGE[1]) -> np.ndarray:
    """Values (n, genes) in [low, high] -> nearest binary chromosomes (n, genes*bits)."""
    vals = np.atleast_2d(np.asarray(values, dtype=float))
    top = (1 << bits) - 1
    levels = np.rint((np.clip(vals, low, high) - low) / (high - low) * top).astype(np.int64)
    shifts = np.arange(bits - 1, -1, -1, dtype=np.int64)
    bits_arr = (levels[..., None] >> shifts) & 1
    return bits_arr.reshape(vals.shape[0], -1).astype(np.uint8)


def random_population(rng: np.random.Generator, size: int, genes: int = N_GENES,
                      bits: int = GENE_BITS) -> np.ndarray:
    """Initial population drawn bit by bit (VI.C.2): (size, genes*bits) of 0/1."""
    return rng.integers(0, 2, size=(size, genes * bits), dtype=np.uint8)


# ---------------------------------------------------------------- fitness (VI.E.3, eq. 6.5)
def fitness(objective: np.ndarray) -> np.ndarray:
    """Eq. 6.5: ``1.001 - (obj_i - obj_min) / (obj_max - obj_min)``; all 1.001 if no spread."""
    obj = np.asarray(objective, dtype=float)
    lo, hi = float(np.min(obj)), float(np.max(obj))
    if not hi > lo:
        return np.full(obj.shape, 1.001)
    return 1.001 - (obj - lo) / (hi - lo)


# ---------------------------------------------------------------- selection (VI.C.4)
def sus(fit: np.ndarray, n_select: int, rng: np.random.Generator) -> np.ndarray:
    """Stochastic universal sampling: ``n_select`` equally spaced pointers, one spin.

    The population is laid on the wheel in shuffled order and the chosen indices are
    returned shuffled. Individual ``i`` is chosen ``floor(e_i)`` or ``ceil(e_i)`` times,
    ``e_i = n_select * fit_i / sum(fit)``.
    """
    fit = np.asarray(fit, dtype=float)
    if np.any(fit < 0) or not np.sum(fit) > 0:
        raise ValueError("SUS needs non-negative fitnesses with a positive sum")
    order = rng.permutation(fit.size)
    edges = np.cumsum(fit[order])
    step = edges[-1] / n_select
    pointers = rng.uniform(0.0, step) + step * np.arange(n_select)
    slots = np.minimum(np.searchsorted(edges, pointers, side="right"), fit.size - 1)
    return rng.permutation(order[slots])


# ---------------------------------------------------------------- recombination (VI.C.5)
def multipoint_crossover(a: np.ndarray, b: np.ndarray, points: int,
                         rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Multi-point crossover: ``points`` distinct cuts in [1, L-1]; alternate sections swap.

    The first section stays with its parent; child 1 takes parent 2's bits in every
    second section after a cut, child 2 the complement.
    """
    length = a.size
    if not 1 <= points <= length - 1:
        raise ValueError(f"crossover points must be in [1, {length - 1}], got {points}")
    cuts = np.sort(rng.choice(np.arange(1, length), size=points, replace=False))
    section = np.searchsorted(cuts, np.arange(length), side="right")
    swap = section % 2 == 1
    return np.where(swap, b, a), np.where(swap, a, b)


def mutate(population: np.ndarray, rng: np.random.Generator, rate: float,
           genes: int = N_GENES, bits: int = GENE_BITS,
           protect: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The thesis's mutation (VI.E.5): with probability ``rate`` an individual has one
    random bit flipped in every gene. ``protect`` (an index) is never mutated, so the
    elite survives. Returns the new population and a mask of mutated individuals."""
    pop = population.copy()
    hit = rng.uniform(size=pop.shape[0]) > 1.0 - rate
    if protect is not None:
        hit[protect] = False
    for i in np.flatnonzero(hit):
        cols = np.arange(genes) * bits + rng.integers(0, bits, size=genes)
        pop[i, cols] ^= 1
    return pop, hit


# ---------------------------------------------------------------- reinsertion (VI.E.6)
def elitist_reinsert(population: np.ndarray, objective: np.ndarray, children: np.ndarray,
                     child_objective: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the ``len(population)`` best of parents and children (lowest objective).

    Ties keep the incumbents (a stable sort with the population first).
    """
    pool = np.concatenate([population, children])
    obj = np.concatenate([objective, child_objective])
    keep = np.argsort(obj, kind="stable")[: population.shape[0]]
    return pool[keep], obj[keep]


# ---------------------------------------------------------------- objective (VI.E.3)
def combined_error(costates: np.ndarray, start: np.ndarray, target: np.ndarray, tf: float,
                   R=None) -> np.ndarray:
    """Summed absolute final-state error of each row of ``costates`` (n, 5) -> (n,)."""
    out = np.empty(costates.shape[0])
    for i, p0 in enumerate(costates):
        ext = costate.integrate(start, p0, tf, R=R)
        err = np.sum(np.abs(costate.final_residual(ext.final[0], target)))
        out[i] = err if np.isfinite(err) and ext.success else 1e6
    return out


class GeneticPlanner:
    """GA planner (chapter VI), registered as ``"genetic"``.

    Options: ``population`` (10-40 in Table XXVI), ``crossover_points`` (1-15 in Table
    XXVII), ``mutation_rate`` (probability an individual mutates on a mutation
    generation; the thesis used 0.01, "mut > 0.99"), ``mutation_interval`` (10),
    ``children`` (2 a generation), ``target_error`` (0.1), ``max_generations``,
    ``max_seconds`` (optional wall-clock cap), ``converge_tol`` (population collapsed
    when every gene's spread is below it), ``seed``/``run`` (stream
    ``missionsim.rng.stream(seed, run, "genetic")``), ``nodes``, ``R``.
    ``max_iterations`` is accepted as another name for ``max_generations``. ``u3_max``:
    the vehicle's top speed (m/s, ``VehicleSpec.max_speed_mps`` by default; None: no
    bound, the thesis's own problem), see :mod:`missionsim.planning.speed`.
    """

    name = "genetic"

    def __init__(self, *, population: int = 20, crossover_points: int = 5,
                 mutation_rate: float = 0.01, mutation_interval: int = 10, children: int = 2,
                 target_error: float = 0.1, max_generations: int = 2000,
                 max_seconds: float | None = None, converge_tol: float = 1e-4,
                 seed: int = 0, run: int = 0, nodes: int = 25, R=None,
                 rng: np.random.Generator | None = None, max_iterations: int | None = None,
                 u3_max: float | None = RANGER.max_speed_mps):
        if max_iterations is not None:  # the registry's common name for the work limit
            max_generations = max_iterations
        self.u3_max = speed.check_top_speed(u3_max)
        if population < 2 or children < 2 or children % 2:
            raise ValueError("population must be >= 2 and children an even number >= 2")
        if not 1 <= crossover_points <= N_GENES * GENE_BITS - 1:
            raise ValueError("crossover_points must be in [1, 104]")
        if max_generations < 0 or mutation_interval < 1 or not 0 <= mutation_rate <= 1:
            raise ValueError("bad generation limit, mutation interval or mutation rate")
        self.population, self.crossover_points = int(population), int(crossover_points)
        self.mutation_rate, self.mutation_interval = float(mutation_rate), int(mutation_interval)
        self.children, self.target_error = int(children), float(target_error)
        self.max_generations, self.max_seconds = int(max_generations), max_seconds
        self.converge_tol, self.nodes = float(converge_tol), int(nodes)
        self.R = costate.weight_matrix(R)
        self.rng = rng if rng is not None else stream(seed, run, "genetic")

    def plan(self, start, target, tf: float) -> Manoeuvre:
        """Search the initial costates that bring ``start`` to ``target`` in ``tf``."""
        start, target, tf = costate.check_problem(start, target, tf)
        t0 = time.perf_counter()
        verdict = speed.unreachable(start, target, tf, self.u3_max)
        if verdict:
            return speed.infeasible_manoeuvre(start, tf, self.nodes, verdict, self.name,
                                              time.perf_counter() - t0)
        run = self._evolve(start, target, tf, t0)
        return self._manoeuvre(start, target, tf, run, time.perf_counter() - t0)

    def _objective(self, chrom, start, target, tf):
        return combined_error(decode(chrom), start, target, tf, self.R)

    def _evolve(self, start, target, tf, t0) -> dict:
        rng = self.rng
        pop = random_population(rng, self.population)
        obj = self._objective(pop, start, target, tf)
        evaluations, history = pop.shape[0], []
        generation, why = 0, "generation limit"
        while True:
            order = np.argsort(obj, kind="stable")
            pop, obj = pop[order], obj[order]
            history.append({"generation": generation, "best": float(obj[0]),
                            "mean": float(np.mean(obj)), "evaluations": evaluations})
            if obj[0] <= self.target_error:
                why = "solved"
                break
            if np.max(np.ptp(decode(pop), axis=0)) < self.converge_tol:
                why = "population converged to a point"
                break
            if generation >= self.max_generations:
                break
            if self.max_seconds is not None and time.perf_counter() - t0 > self.max_seconds:
                why = "time limit"
                break
            generation += 1
            kids = self._offspring(pop, obj)
            kid_obj = self._objective(kids, start, target, tf)
            evaluations += kids.shape[0]
            pop, obj = elitist_reinsert(pop, obj, kids, kid_obj)
            if generation % self.mutation_interval == 0:
                best = int(np.argmin(obj))
                pop, hit = mutate(pop, rng, self.mutation_rate, protect=best)
                if np.any(hit):
                    obj = obj.copy()
                    obj[hit] = self._objective(pop[hit], start, target, tf)
                    evaluations += int(np.sum(hit))
        return {"best": decode(pop[0])[0], "error": float(obj[0]), "generations": generation,
                "evaluations": evaluations, "why": why, "history": history}

    def _offspring(self, pop, obj) -> np.ndarray:
        parents = sus(fitness(obj), self.children, self.rng)
        kids = []
        for i in range(0, self.children, 2):
            a, b = pop[parents[i]], pop[parents[i + 1]]
            kids.extend(multipoint_crossover(a, b, self.crossover_points, self.rng))
        return np.array(kids, dtype=np.uint8)

    def _manoeuvre(self, start, target, tf, run, seconds) -> Manoeuvre:
        times = np.linspace(0.0, tf, self.nodes)
        dense = np.union1d(times, np.linspace(0.0, tf, 401))
        ext = costate.integrate(start, run["best"], tf, R=self.R, t_eval=dense)
        traj_dense = ext.nodes[0]
        q_d = traj_dense[:, : costate.N_STATE]
        p_d = traj_dense[:, costate.N_STATE : 2 * costate.N_STATE]
        u_dense = costate.optimal_control(q_d, p_d, np.linalg.inv(self.R))
        traj = traj_dense[np.searchsorted(dense, times)]
        q, p = traj[:, : costate.N_STATE], traj[:, costate.N_STATE : 2 * costate.N_STATE]
        u = costate.optimal_control(q, p, np.linalg.inv(self.R))
        res = costate.final_residual(traj[-1], target)
        too_fast = speed.over_speed(u_dense[:, 2], self.u3_max)
        solved = run["why"] == "solved" and not too_fast
        min_u3 = float(np.min(u[:, 2]))
        reason = (f"{run['why']} after {run['generations']} generations: combined error "
                  f"{run['error']:.4f} (target {self.target_error})")
        if min_u3 < 0:
            reason += f"; backward motion (min u3 = {min_u3:.3f} m/s)"
        reason += too_fast
        info = {"costates_initial": run["best"].tolist(), "costates_final": p[-1].tolist(),
                "combined_error": run["error"], "generations": run["generations"],
                "evaluations": run["evaluations"], "termination": run["why"],
                "history": run["history"], "min_u3": min_u3, "backward": min_u3 < 0,
                "max_u3": float(np.max(u_dense[:, 2])),
                "population": self.population, "crossover_points": self.crossover_points}
        return Manoeuvre(times=times, states=q, controls=u, cost=float(traj[-1, -1]),
                         iterations=run["generations"], constraint_error=float(np.max(np.abs(res))),
                         converged=solved, reason=reason, method=self.name, seconds=seconds,
                         info=info)
