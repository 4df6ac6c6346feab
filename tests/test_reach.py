"""The infeasibility certificate: the support bound of the discretised vehicle's reach."""

import numpy as np
import pytest

from missionsim.planning import reach
from missionsim.planning.discretise import Discretisation
from missionsim.planning.dpip import DPIPPlanner
from missionsim.planning.dpip_batch import BatchDPIPPlanner

LO = np.array([-np.inf, -np.inf, 0.01])
HI = np.array([np.inf, np.inf, 2.5])


@pytest.mark.parametrize("m", [1, 2, 4, 6])
def test_simpson_weights_sum_to_one_with_mean_index_m(m):
    w = reach.simpson_weights(m)
    assert w.sum() == pytest.approx(1.0)
    assert w @ np.arange(2 * m + 1) == pytest.approx(m)   # the Lipschitz constant used


@pytest.mark.parametrize("m", [2, 4, 8])
def test_first_interval_dead_behind_makes_one_third_of_an_interval(m):
    # Hand-worked: the nose starts pointing away from w (e0 . w = -1). Half a turn
    # between Simpson points (da = pi) puts the odd points (weight 4/6m each, m of them:
    # 2/3) along w and the even ones (1/6m at the ends, 2/6m at the m - 1 inner ones:
    # 1/3) against it: S = 2/3 - 1/3 = 1/3, and the bound finds nothing higher.
    omega = reach.simpson_weights(m)
    w = np.array([-1.0, 0.0, 0.0])
    assert reach._first_interval(np.array([[np.pi, 0.0]]), 0.0, 0.0, omega, w)[0] == \
        pytest.approx(1.0 / 3.0)
    bound, best, _ = reach.torus_sup(lambda d: reach._first_interval(d, 0.0, 0.0, omega, w),
                                     float(m), tol=1e-3)
    assert 1.0 / 3.0 - 1e-6 <= best <= bound <= 1.0 / 3.0 + 1e-3 + 1e-12


def test_first_interval_straight_ahead_makes_a_whole_interval():
    b = reach.support_bound(np.zeros(5), [0, 0, 2.0, 0, 0], 1.0, 25, 4, LO, HI)
    assert b["first"] == pytest.approx(1.0) and b["reach_m"] == pytest.approx(2.5)


@pytest.mark.parametrize("seed", range(4))
def test_branch_and_bound_is_an_upper_bound_of_a_brute_force_grid(seed):
    rng = np.random.default_rng(seed)
    omega = reach.simpson_weights(4)
    w = rng.normal(size=3)
    w /= np.linalg.norm(w)
    a0, b0, bt = rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)
    g = np.linspace(-np.pi, np.pi, 361)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    spacing = g[1] - g[0]
    for f in (lambda d: reach._first_interval(d, a0, b0, omega, w),
              lambda d: reach._last_interval(d, bt, omega, w)):
        dense = float(f(grid).max())
        bound, best, where = reach.torus_sup(f, 4.0, tol=1e-3)
        assert f(where[None])[0] == pytest.approx(best)   # an attained value
        assert best >= dense - 4.0 * spacing               # as good as the dense grid
        assert bound >= dense - 1e-12                      # never below an attained value
        assert bound - best <= 1e-3 + 1e-12                # tight to the tolerance


def test_target_behind_at_n25_has_the_hand_worked_reach():
    # first interval 1/3 (above), 22 middle ones and the last (final heading free, pitch
    # 0, w horizontal: 1) at full speed: (23 + 1/3) x 2.5 m/s x 1/24 s = 2.4306 m
    b = reach.support_bound(np.zeros(5), [0, 0, -2.45, 0, 0], 1.0, 25, 4, LO, HI)
    assert b["reach_m"] == pytest.approx((23 + 1 / 3) * 2.5 / 24, abs=2.5 / 24 * 1.1e-3)
    assert b["last"] == pytest.approx(1.0)


def _random_controls(rng, m, h):
    U = rng.normal(scale=3.0, size=(m, 3))
    chatter = rng.random(m) < 0.3          # half a turn or more between Simpson points
    U[chatter, 0] = rng.choice([-1, 1], chatter.sum()) * rng.uniform(0.8, 1.2) * np.pi * 8 / h
    U[:, 2] = rng.choice([0.01, 2.5, rng.uniform(0.01, 2.5)], m)
    return U


@pytest.mark.parametrize("nodes", [3, 10, 25])
def test_no_reachable_target_is_ever_certified_infeasible(nodes):
    # a target that controls within the bounds reach (by construction) is feasible: the
    # certificate must never fire on it, and the bound is never below the reached offset
    rng = np.random.default_rng(nodes)
    disc = Discretisation(nodes, 1.0)
    for _ in range(25):
        start = np.r_[rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5), 0.0, 0.0, 0.0]
        X = disc.rollout(start, _random_controls(rng, nodes - 1, disc.h))
        target = X[-1].copy()
        b = reach.support_bound(start, target, 1.0, nodes, 4, LO, HI)
        assert np.linalg.norm(target[2:5]) <= b["reach_m"] * (1 + 1e-9) + 1e-12
        assert reach.infeasible_reason(start, target, 1.0, nodes, 4, LO, HI) == ""


def test_fast_straight_runs_along_the_edge_of_reach_are_not_certified():
    # u3 = 2.5 straight ahead reaches exactly u3_max tf: feasible, on the bound
    disc = Discretisation(25, 1.0)
    U = np.tile([0.0, 0.0, 2.5], (24, 1))
    target = disc.rollout(np.zeros(5), U)[-1]
    assert reach.infeasible_reason(np.zeros(5), target, 1.0, 25, 4, LO, HI) == ""


@pytest.mark.parametrize("planner", [DPIPPlanner, BatchDPIPPlanner])
def test_target_behind_beyond_the_support_bound_is_reported_infeasible(planner):
    # 2.45 m behind in 1 s is within u3_max tf = 2.5 m but beyond the 2.431 m the
    # vehicle can cover backwards once the first interval's turn is counted
    p = planner()
    m = p.plan(np.zeros(5), [0, 0, -2.45, 0, 0], 1.0) if planner is DPIPPlanner \
        else p.plan_many([(np.zeros(5), [0, 0, -2.45, 0, 0], 1.0)])[0]
    assert not m.converged and m.iterations == 0 and m.info["infeasible"]
    assert m.reason.startswith("infeasible: the target is 2.45 m away, 180 deg off")
    assert "at most 2.431 m" in m.reason and "at most 0.334" in m.reason


def test_bounded_turn_rate_certifies_a_turn_that_takes_too_long():
    # |u1|, |u2| <= 1 rad/s: in 0.5 s the nose turns at most 0.5 rad, so a target behind
    # cannot be approached at all (reach < 0)
    m = DPIPPlanner(lower=(-1.0, -1.0, 0.01), upper=(1.0, 1.0, 2.0)).plan(
        np.zeros(5), [0, 0, -0.5, 0, 0], 0.5)
    assert not m.converged and m.iterations == 0
    assert m.reason.startswith("infeasible") and "rates bounded" in m.reason
    b = reach.support_bound(np.zeros(5), [0, 0, -0.5, 0, 0], 0.5, 25, 4,
                            np.array([-1.0, -1.0, 0.01]), np.array([1.0, 1.0, 2.0]))
    # hand-worked: at t the nose is within 0.5 rad of straight ahead, e . w <= -cos(0.5)
    assert b["middle"] <= -np.cos(0.5) + 1e-3


# (N, offset, final pitch, feasible?) at tf 1 s: feasibility from CasADi + IPOPT's
# multi-start optimum (`optimality.reference_optimum`), certificate from the bound
GRID = [
    (10, (-2.2, 0, 0), 0.0), (10, (-2.35, 0, 0), 0.0), (10, (-2.45, 0, 0), 0.0),
    (10, (0, 2.45, 0), 0.0), (10, (0, 0, 2.45), 0.0), (10, (0, -2.3, 0), 0.0),
    (25, (-2.3, 0, 0), 0.0), (25, (-2.4, 0, 0), 0.0), (25, (-2.45, 0, 0), 0.0),
    (25, (0, 2.45, 0), 0.0), (25, (0, 0, 2.45), 0.0), (25, (0, 0, -2.45), 0.5),
    (25, (-1.44, 0, 1.92), 0.3),
]


@pytest.mark.slow
@pytest.mark.parametrize("nodes,offset,pitch", GRID, ids=str)
def test_certificate_agrees_with_ipopt_on_a_grid_of_edge_cases(nodes, offset, pitch):
    pytest.importorskip("casadi", reason="casadi (dev dependency) not installed")
    from missionsim.planning.optimality import reference_optimum
    from missionsim.planning.steps import Step

    target = np.r_[0.0, pitch, offset]
    why = reach.infeasible_reason(np.zeros(5), target, 1.0, nodes, 4, LO, HI)
    ref = reference_optimum(Step(np.zeros(5), target, 1.0, nodes))
    if why:  # certified infeasible: no reference start may solve it
        assert ref is None, (why, ref["cost"])
    if ref is not None:  # feasible: never certified, and DPIP solves it
        assert why == ""
        m = DPIPPlanner(nodes=nodes).plan(np.zeros(5), target, 1.0)
        assert m.converged, m.reason
        assert m.cost <= ref["cost"] * (1 + 1e-4)
