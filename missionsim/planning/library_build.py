"""Build the manoeuvre library of :mod:`missionsim.planning.library`.

    python -m missionsim.planning.library_build [--out PATH] [--workers 2]

needs CasADi (a development dependency). For every point of the library's grid (one
problem: start heading 0 at the origin, the body-frame target of the point, tf
:data:`~missionsim.planning.library.LIBRARY_TF_S`, :data:`~missionsim.planning.library.
LIBRARY_NODES` nodes, u3 in [0.01, 2.5] m/s):

1. multi-start CasADi + IPOPT (tolerance 1e-10) from the reference's fixed first guesses
   (:func:`missionsim.planning.optimality.first_guesses`: the thesis's, the line and
   turn-fly-turn guesses, the two turns and the two pitch loops);
2. continuation: every point is solved again from its grid neighbours' optima (one step
   along each axis) whose shape (:func:`library.shape_signature`) it has not got, keeping any
   cheaper optimum, until a sweep changes nothing (at most ``--sweeps``): a local
   minimum that the fixed starts fell into at one point is replaced by the neighbours'
   lower one;
3. the optimum is polished and its terminal multipliers taken from DPIP itself, started
   from it (least-squares multipliers); a point DPIP does not confirm is reported.

On the mirror plane (dead ahead or behind, or vertical) the two mirror images of an
optimum are equally good; the one turning left (net heading change >= 0) is stored.
Writes the arrays atomically (a temporary file renamed) with the grid axes.

``--reuse PATH``: step 1 takes the optimum of a grid point from an earlier library (same
problem: same nodes, tf and bounds) when all five of the point's axis values are on that
library's grid, and solves only the new points; steps 2 and 3 run on every point as
before (so a reused optimum can still be replaced by a neighbour's cheaper one, and is
confirmed by DPIP again). A grid refined by adding axis values is then built in the
time of its new points.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from missionsim.planning import library as lib
from missionsim.planning.discretise import Discretisation
from missionsim.planning.optimality import first_guesses
from missionsim.planning.steps import Step

U3_MIN, U3_MAX = 0.01, 2.5


def _grid():
    return list(itertools.product(*[range(len(a)) for a in lib.AXES]))


def _canonical(index) -> tuple:
    """The grid point whose problem is the same (all azimuths of a vertical offset, all
    directions of a zero offset)."""
    if lib.RADIUS_M[index[2]] == 0.0:
        return (0, 0, *index[2:])
    if lib.ELEVATION_DEG[index[1]] in (-90.0, 90.0):
        return (0, *index[1:])
    return tuple(index)


def _solver():
    from missionsim.planning.reference import CasadiReference

    global _REF, _DISC
    if "_REF" not in globals():
        _REF = CasadiReference(lib.LIBRARY_NODES, lib.LIBRARY_TF_S, "ipopt", u3_min=U3_MIN,
                               u3_max=U3_MAX)
        _DISC = Discretisation(lib.LIBRARY_NODES, lib.LIBRARY_TF_S)
    return _REF, _DISC


def _best(index, guesses) -> tuple[float, np.ndarray | None]:
    ref, disc = _solver()
    start, target = lib.grid_problem(index)
    best_cost, best_u = np.inf, None
    for U in guesses:
        U = np.array(U, float)
        U[:, 2] = np.clip(U[:, 2], 1.5 * U3_MIN, 0.99 * U3_MAX)
        out = ref.solve(start, target, U, disc.rollout(start, U))
        if out["success"] and out["cost"] < best_cost:
            best_cost, best_u = out["cost"], out["controls"]
    return best_cost, best_u


def _first_pass(index):
    start, target = lib.grid_problem(index)
    step = Step(start, target, lib.LIBRARY_TF_S, lib.LIBRARY_NODES)
    # the fixed guesses (the two random ones left out: the continuation sweeps explore)
    return index, *_best(index, first_guesses(step, U3_MIN, U3_MAX)[:7])


def _reused(index, old) -> tuple[float, np.ndarray] | None:
    """The optimum of grid point ``index`` in the earlier library ``old`` (a dict of its
    arrays), or None if one of the point's axis values is not on its grid."""
    where = []
    for axis, name, i in zip(lib.AXES, ("azimuth", "elevation", "radius", "start_pitch",
                                        "final_pitch"), index, strict=True):
        hit = np.flatnonzero(np.isclose(old[name], axis[i], rtol=0.0, atol=1e-12))
        if hit.size == 0:
            return None
        where.append(int(hit[0]))
    return float(old["cost"][tuple(where)]), np.array(old["controls"][tuple(where)], float)


def _continue(job):
    index, guesses = job
    return index, *_best(index, guesses)


def _neighbours(index):
    for axis in range(5):
        for delta in (-1, 1):
            j = list(index)
            j[axis] += delta
            if 0 <= j[axis] < len(lib.AXES[axis]):
                yield _canonical(j)


def _other_shapes(found, index) -> list:
    """The neighbours' optima of shapes (:func:`library.shape_signature`) that the point's own
    optimum and each other's do not have: only those can lead to another minimum."""
    own = found[index][1]
    seen = [] if own is None else [lib.shape_signature(own, lib.LIBRARY_TF_S)]
    out = []
    for j in sorted(set(_neighbours(index)) - {index}):
        u = found[j][1]
        if u is None:
            continue
        shape = lib.shape_signature(u, lib.LIBRARY_TF_S)
        if all(np.any(np.abs(shape - s) > lib.SHAPE_TOL_RAD) for s in seen):
            seen.append(shape)
            out.append(u)
    return out


def _polish(job):
    """DPIP from the optimum: its own multipliers, and a check that it is a KKT point."""
    from missionsim.planning.dpip import DPIPPlanner

    index, U = job
    start, target = lib.grid_problem(index)
    planner = DPIPPlanner(nodes=lib.LIBRARY_NODES, multiplier_guess="least-squares",
                          u3_min=U3_MIN, u3_max=U3_MAX)
    m = planner.plan(start, target, lib.LIBRARY_TF_S, initial_controls=U)
    return index, m.converged, float(m.cost), np.asarray(m.controls), np.array(m.info["nu"])


def _mirror_left(U, nu):
    """The left-turning mirror image of an optimum on the mirror plane."""
    if np.sum(U[:, 0]) < 0:
        U = U * np.array([-1.0, 1.0, 1.0])
        nu = nu * np.array([1.0, 1.0, -1.0, 1.0])
    return U, nu


def build(out: Path, workers: int = 2, sweeps: int = 3, reuse: Path | None = None) -> dict:
    points = sorted({_canonical(i) for i in _grid()})
    t0 = time.perf_counter()
    found = {}
    if reuse is not None:
        with np.load(reuse) as f:
            old = {k: f[k] for k in f.files}
        for i in points:
            if (r := _reused(i, old)) is not None:
                found[i] = r
    todo = [i for i in points if i not in found]
    with Pool(workers) as pool:
        found.update({i: (c, u) for i, c, u in pool.imap_unordered(_first_pass, todo, 8)})
        print(f"first pass: {len(points)} problems, {len(points) - len(todo)} reused, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
        for sweep in range(sweeps):
            jobs = [(i, g) for i in points if (g := _other_shapes(found, i))]
            changed = 0
            for i, c, u in pool.imap_unordered(_continue, jobs, 8):
                if c < found[i][0] * (1.0 - 1e-7):
                    found[i] = (c, u)
                    changed += 1
            print(f"continuation sweep {sweep + 1}: {changed} improved, "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)
            if not changed:
                break
        missing = [i for i in points if found[i][1] is None]
        if missing:
            raise RuntimeError(f"no start solved {len(missing)} grid points, e.g. "
                               f"{lib.grid_problem(missing[0])}")
        polished = {i: r for i, *r in pool.imap_unordered(
            _polish, [(i, found[i][1]) for i in points], 8)}
    shape = tuple(len(a) for a in lib.AXES)
    controls = np.empty(shape + (lib.LIBRARY_NODES - 1, 3))
    nu, cost = np.empty(shape + (4,)), np.empty(shape)
    unconfirmed = []
    for index in _grid():
        c = _canonical(index)
        ok, dcost, U, n = polished[c]
        if not ok or abs(dcost - found[c][0]) > 1e-6 * found[c][0]:
            unconfirmed.append((c, ok, dcost, found[c][0]))
            U, n = found[c][1], np.zeros(4)
        on_plane = (lib.AZIMUTH_DEG[c[0]] in (0.0, 180.0)
                    or lib.ELEVATION_DEG[c[1]] in (-90.0, 90.0) or lib.RADIUS_M[c[2]] == 0)
        if on_plane:
            U, n = _mirror_left(U, n)
        controls[index], nu[index], cost[index] = U, n, found[c][0]
    for c, ok, dcost, icost in sorted(set(unconfirmed)):
        print(f"DPIP did not confirm {c}: converged={ok}, cost {dcost:.6g} vs IPOPT "
              f"{icost:.6g} (multipliers left at zero)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".npz")
    os.close(fd)
    np.savez_compressed(tmp, controls=controls.astype(np.float32), nu=nu.astype(np.float32),
                        cost=cost.astype(np.float32), azimuth=lib.AZIMUTH_DEG,
                        elevation=lib.ELEVATION_DEG, radius=lib.RADIUS_M,
                        start_pitch=lib.START_PITCH_RAD, final_pitch=lib.FINAL_PITCH_RAD)
    os.chmod(tmp, 0o644)
    os.replace(tmp, out)
    return {"points": len(points), "reused": len(points) - len(todo),
            "unconfirmed": len(set(unconfirmed)), "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=lib.PATH)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweeps", type=int, default=3)
    ap.add_argument("--reuse", type=Path, default=None,
                    help="an earlier library whose optima are taken for the grid points "
                         "it has (only new points are solved from scratch)")
    args = ap.parse_args(argv)
    if args.workers < 1 or args.sweeps < 0:
        print("--workers must be >= 1 and --sweeps >= 0", file=sys.stderr)
        return 2
    if args.reuse is not None and not args.reuse.is_file():
        print(f"--reuse {args.reuse}: no such file", file=sys.stderr)
        return 2
    print(build(args.out, args.workers, args.sweeps, args.reuse))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
