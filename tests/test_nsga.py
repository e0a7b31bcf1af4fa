"""The paper's NSGA-II operators, the hypervolume and the designs-of-interest rule."""

import numpy as np
from numpy.testing import assert_allclose

from workbench.indicators import hypervolume, non_dominated
from workbench.nsga import PaperVariation, SuspensionProblem
from workbench.interest import select_designs_of_interest
from workbench.vehicle import DesignBounds

PROBLEM = SuspensionProblem(DesignBounds())


class _Alg:
    def __init__(self, n_gen):
        self.n_gen = n_gen


def children(op, n=4000, gen=1, seed=0):
    rng = np.random.default_rng(seed)
    xl, xu = PROBLEM.xl, PROBLEM.xu
    X = xl + (xu - xl) * rng.random((2, n, 6))
    return X, op._do(PROBLEM, X, random_state=np.random.default_rng(seed + 1), algorithm=_Alg(gen))[0]


def test_intermediate_crossover_stays_in_the_parents_box():
    X, C = children(PaperVariation(crossover_probability=1.0))
    lo, hi = np.minimum(X[0], X[1]), np.maximum(X[0], X[1])
    assert np.all(C >= lo - 1e-9) and np.all(C <= hi + 1e-9)
    # u ~ U(0, 1) per variable: the child's relative position between its parents is uniform, mean 1/2.
    # 4000 × 6 samples: standard error 0.29/155 ≈ 0.002; 0.01 is 5 standard errors.
    t = (C - X[0]) / (X[1] - X[0])
    assert abs(t.mean() - 0.5) < 0.01


def test_crossover_fraction_is_the_papers():
    X, C = children(PaperVariation(crossover_probability=0.8))
    lo, hi = np.minimum(X[0], X[1]), np.maximum(X[0], X[1])
    inside = np.all((C >= lo - 1e-9) & (C <= hi + 1e-9), axis=1)
    # Crossover children always lie inside the parents' box; a mutation child does so for all six
    # variables only rarely (p < 1 %). Binomial(4000, 0.8): sd 0.0063, so ±0.03 is ~4.5 sd.
    assert abs(inside.mean() - 0.8) < 0.03


def test_gaussian_mutation_shrinks_and_respects_bounds():
    op = PaperVariation(crossover_probability=0.0, scale=0.1, shrink=1.0, generations=10)
    X, early = children(op, gen=1)
    _, late = children(op, gen=10)  # k = 9 of 10 generations done: σ = 0.1 · 0.1 · range
    rng_width = PROBLEM.xu - PROBLEM.xl
    spread_early = np.std((early - X[0]) / rng_width, axis=0)
    spread_late = np.std((late - X[0]) / rng_width, axis=0)
    assert np.all(early >= PROBLEM.xl) and np.all(early <= PROBLEM.xu)
    # σ/range = 0.1 at k = 0 (clipping at the bounds shrinks the sample sd slightly, by < 15 %).
    assert np.all((spread_early > 0.085) & (spread_early < 0.101))
    assert_allclose(spread_late, 0.01, rtol=0.1)  # no clipping at this σ; sample sd within 10 %


def test_operator_is_seeded():
    _, a = children(PaperVariation(), seed=3)
    _, b = children(PaperVariation(), seed=3)
    assert np.array_equal(a, b)


def test_hypervolume_against_inclusion_exclusion():
    ideal, nadir = np.zeros(3), np.ones(3)
    a, b = np.array([0.2, 0.5, 0.6]), np.array([0.5, 0.1, 0.7])
    vol = lambda p: np.prod(1 - p)  # noqa: E731
    exact = vol(a) + vol(b) - vol(np.maximum(a, b))
    assert_allclose(hypervolume(np.stack([a, b]), ideal, nadir), exact, rtol=1e-12)
    # Normalisation: scaling the box scales nothing in normalised units.
    assert_allclose(hypervolume(np.stack([a, b]) * 4, ideal, nadir * 4), exact, rtol=1e-12)
    assert hypervolume(np.array([[1.2, 0.1, 0.1]]), ideal, nadir) == 0.0  # beyond the reference point


def test_non_dominated():
    F = np.array([[1, 2, 3], [2, 1, 3], [2, 2, 4], [1, 2, 3.5]])
    assert list(non_dominated(F)) == [0, 1]


def test_designs_of_interest_rule():
    F = np.array([
        [0.20, 0.120, 40.0],   # best F1 but worse road holding than x_R
        [0.30, 0.100, 35.0],   # comfortable, F2 <= ref, F3 < 127: x_TP
        [0.31, 0.099, 30.0],
        [0.50, 0.090, 20.0],   # best F2 and F3
    ])
    ref = np.array([0.5, 0.105, 32.0])
    idx, note = select_designs_of_interest(F, ref, comfort_limit=0.315, stroke_limit=127)
    assert idx == {"x_T1": 0, "x_T2": 3, "x_T3": 3, "x_TP": 1} and note is None
    idx, note = select_designs_of_interest(F, ref, comfort_limit=0.25, stroke_limit=127)
    assert idx["x_TP"] == 1 and "no front point has F1 < 0.25" in note
    idx, note = select_designs_of_interest(F, np.array([0.5, 0.05, 32.0]), comfort_limit=0.315, stroke_limit=127)
    assert idx["x_TP"] is None and "does not exist" in note
