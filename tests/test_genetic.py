"""GA operators of chapter VI, each alone, and the planner's seeding and elitism."""

import numpy as np
import pytest

from missionsim.planning import genetic as ga


def rng(seed=0):
    return np.random.default_rng(seed)


def test_encode_decode_round_trip_to_gene_resolution():
    values = rng().uniform(-4, 4, (50, 5))
    back = ga.decode(ga.encode(values))
    assert np.max(np.abs(back - values)) <= 8 / (2**21 - 1) / 2 + 1e-12  # ~1.9e-6: 4 decimals
    np.testing.assert_allclose(ga.decode(ga.encode([[-4, 4, 0, -1, 1]])), [[-4, 4, 0, -1, 1]],
                               atol=4e-6)
    assert ga.encode(values).shape == (50, 105)


def test_decode_is_msb_first_linear_map():
    chrom = np.zeros((1, 105), dtype=np.uint8)
    chrom[0, :21] = 1  # gene 0 all ones -> high end
    chrom[0, 21] = 1  # gene 1 MSB only -> just above the middle
    vals = ga.decode(chrom)[0]
    assert vals[0] == pytest.approx(4.0)
    assert vals[1] == pytest.approx(-4 + 8 * 2**20 / (2**21 - 1))
    assert vals[2] == pytest.approx(-4.0)


def test_fitness_eq_6_5():
    f = ga.fitness([0.5, 1.0, 2.5])
    np.testing.assert_allclose(f, [1.001, 1.001 - 0.25, 0.001])
    np.testing.assert_allclose(ga.fitness([2.0, 2.0]), [1.001, 1.001])


def test_sus_counts_are_floor_or_ceil_of_expectation_and_unbiased():
    fit = np.array([4.0, 2.0, 1.0, 0.5, 0.5])
    n = 8
    expected = n * fit / fit.sum()
    g = rng(5)
    totals = np.zeros(fit.size)
    trials = 4000
    for _ in range(trials):
        counts = np.bincount(ga.sus(fit, n, g), minlength=fit.size)
        assert counts.sum() == n
        assert np.all(counts >= np.floor(expected)) and np.all(counts <= np.ceil(expected))
        totals += counts
    np.testing.assert_allclose(totals / trials, expected, atol=0.05)


def test_sus_two_pointers_pick_the_dominant_individual_at_least_once():
    fit = np.array([3.0, 0.5, 0.5, 0.5, 0.5])  # more than half of the wheel
    g = rng(1)
    for _ in range(200):
        assert 0 in ga.sus(fit, 2, g)


def test_sus_rejects_bad_fitness():
    with pytest.raises(ValueError):
        ga.sus(np.array([0.0, 0.0]), 2, rng())


@pytest.mark.parametrize("points", [1, 3, 5, 15, 104])
def test_multipoint_crossover_preserves_gene_material(points):
    g = rng(points)
    a = g.integers(0, 2, 105, dtype=np.uint8)
    b = g.integers(0, 2, 105, dtype=np.uint8)
    c1, c2 = ga.multipoint_crossover(a, b, points, g)
    # every locus keeps the parents' pair of alleles, split between the two children
    assert np.all(np.sort(np.stack([c1, c2]), axis=0) == np.sort(np.stack([a, b]), axis=0))
    # the children switch parents exactly at the cut points
    source = np.where(a == b, -1, np.where(c1 == a, 0, 1))
    assert source[source >= 0][0] == 0  # first section stays with parent 1
    switches = np.count_nonzero(np.diff(source[source >= 0]))
    assert switches <= points


def test_multipoint_crossover_sections_alternate():
    a = np.zeros(10, dtype=np.uint8)
    b = np.ones(10, dtype=np.uint8)
    c1, c2 = ga.multipoint_crossover(a, b, 3, rng(2))
    assert c1[0] == 0 and np.count_nonzero(np.diff(c1)) == 3
    np.testing.assert_array_equal(c1 + c2, 1)


def test_crossover_rejects_bad_point_counts():
    with pytest.raises(ValueError):
        ga.multipoint_crossover(np.zeros(5), np.ones(5), 5, rng())


def test_mutation_flips_one_bit_in_every_gene_and_spares_the_protected():
    pop = np.zeros((6, 105), dtype=np.uint8)
    new, hit = ga.mutate(pop, rng(), rate=1.0, protect=2)
    assert not hit[2] and np.all(new[2] == 0)
    for i in np.flatnonzero(hit):
        per_gene = new[i].reshape(5, 21).sum(axis=1)
        np.testing.assert_array_equal(per_gene, 1)
    same, none = ga.mutate(pop, rng(), rate=0.0)
    assert not none.any() and np.array_equal(same, pop)


def test_mutation_rate_is_per_individual_probability():
    pop = np.zeros((20000, 105), dtype=np.uint8)
    _, hit = ga.mutate(pop, rng(3), rate=0.01)
    assert hit.mean() == pytest.approx(0.01, abs=0.003)


def test_elitist_reinsertion_keeps_the_best():
    pop = np.arange(4)[:, None] * np.ones((4, 3), dtype=np.uint8)
    obj = np.array([0.5, 0.1, 0.9, 0.3])
    kids = np.full((2, 3), 7, dtype=np.uint8)
    new, new_obj = ga.elitist_reinsert(pop, obj, kids, np.array([0.2, 5.0]))
    np.testing.assert_allclose(new_obj, [0.1, 0.2, 0.3, 0.5])
    assert new[0, 0] == 1 and new[1, 0] == 7
    worse, worse_obj = ga.elitist_reinsert(pop, obj, kids, np.array([9.0, 9.0]))
    np.testing.assert_allclose(np.sort(worse_obj), np.sort(obj))


def test_planner_best_error_never_gets_worse_and_is_reproducible():
    target = [0, 0, 1, 0, 0]
    opts = dict(population=8, max_generations=25, mutation_rate=0.5, mutation_interval=3)
    a = ga.GeneticPlanner(seed=7, **opts).plan(np.zeros(5), target, 1.0)
    b = ga.GeneticPlanner(seed=7, **opts).plan(np.zeros(5), target, 1.0)
    c = ga.GeneticPlanner(seed=8, **opts).plan(np.zeros(5), target, 1.0)
    best = [h["best"] for h in a.info["history"]]
    assert all(later <= earlier for earlier, later in zip(best, best[1:], strict=False))
    assert a.info["costates_initial"] == b.info["costates_initial"]
    assert a.info["history"] == b.info["history"]
    assert a.info["costates_initial"] != c.info["costates_initial"]
    assert a.iterations <= 25
    np.testing.assert_allclose(a.info["combined_error"],
                               np.sum(np.abs(a.final_state - target)), atol=1e-6)


def test_planner_reports_solved_when_target_error_is_loose():
    m = ga.GeneticPlanner(population=6, target_error=100.0, seed=1).plan(
        np.zeros(5), [0, 0, 1, 0, 0], 1.0)
    assert m.converged and m.info["termination"] == "solved" and m.iterations == 0


def test_planner_generation_limit_is_respected():
    m = ga.GeneticPlanner(population=6, max_generations=3, target_error=0.0,
                          converge_tol=0.0, seed=2).plan(np.zeros(5), [0, 0, 1, 0, 0], 1.0)
    assert not m.converged and m.iterations == 3 and "generation limit" in m.reason


def test_combined_error_is_zero_at_the_known_straight_line_costates():
    err = ga.combined_error(np.array([[0, 0, 1.0, 0, 0], [0, 0, 0.5, 0, 0]]), np.zeros(5),
                            np.array([0, 0, 1.0, 0, 0]), 1.0)
    np.testing.assert_allclose(err, [0.0, 0.5], atol=1e-8)


def test_max_iterations_is_an_alias_of_the_generation_limit():
    m = ga.GeneticPlanner(population=6, max_iterations=2, target_error=0.0, converge_tol=0.0,
                          seed=2).plan(np.zeros(5), [0, 0, 1, 0, 0], 1.0)
    assert m.iterations == 2
