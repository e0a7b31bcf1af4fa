"""NSGA-II with the paper's operators, as pymoo components (paper Table 7).

The paper ran MATLAB's ``gamultiobj``: tournament selection, intermediate crossover with a
crossover fraction of 0.8, Gaussian mutation for the remaining 0.2, Pareto fraction 1. In that
scheme a child is made *either* by crossover (with probability 0.8) *or* by mutating one parent
(0.2); it is not crossed and then mutated. :class:`PaperVariation` reproduces this as one
pymoo variation operator, used with pymoo's NSGA-II (binary tournament on rank and crowding
distance, Deb et al. 2002) and no separate mutation step.

* Intermediate crossover: child = p1 + ratio · u ⊙ (p2 − p1), u ~ U(0, 1) per variable
  (ratio 1: the child lies in the box spanned by its parents).
* Gaussian mutation: child = p1 + σ_k ⊙ N(0, 1), σ_k = scale · (1 − shrink · k/G) · (upper −
  lower) at generation k of G (the standard deviation shrinks linearly to 0 with shrink = 1);
  the child is clipped to the bounds.

pymoo hands every operator the algorithm's seeded ``numpy.random.Generator``: a study with the
same seed makes the same choices.
"""

from __future__ import annotations

import numpy as np
from pymoo.core.crossover import Crossover
from pymoo.core.problem import Problem

from workbench.space import DesignSpace
from workbench.vehicle import DesignBounds


class PaperVariation(Crossover):
    """Intermediate crossover (probability ``crossover_probability``) or Gaussian mutation."""

    def __init__(self, *, crossover_probability: float = 0.8, ratio: float = 1.0, scale: float = 1.0,
                 shrink: float = 1.0, generations: int = 30) -> None:
        super().__init__(n_parents=2, n_offsprings=1, prob=1.0)
        self.crossover_probability = crossover_probability
        self.ratio = ratio
        self.scale = scale
        self.shrink = shrink
        self.generations = generations

    def _do(self, problem, X, *args, random_state=None, algorithm=None, **kwargs):
        # X: (n_parents = 2, n_matings, n_var) -> (n_offsprings = 1, n_matings, n_var)
        p1, p2 = X[0], X[1]
        n, n_var = p1.shape
        xl, xu = problem.xl, problem.xu
        cross = random_state.random(n) < self.crossover_probability
        u = random_state.random((n, n_var))
        child_cross = p1 + self.ratio * u * (p2 - p1)
        k = 0 if algorithm is None else max(algorithm.n_gen - 1, 0)  # generations completed
        sigma = self.scale * max(0.0, 1.0 - self.shrink * k / self.generations) * (xu - xl)
        child_mut = p1 + sigma * random_state.standard_normal((n, n_var))
        child = np.where(cross[:, None], child_cross, child_mut)
        return np.clip(child, xl, xu)[None]


class SuspensionProblem(Problem):
    """Minimise (F1, F2, F3) over a study's design space (the six design variables within the
    bounds of Eqs. 39-44, and any vehicle variables), subject to ``n_constraints`` inequalities
    g <= 0 (a study's ``[constraints]``).

    Evaluation happens outside pymoo (ask/tell), against the study archive.
    """

    def __init__(self, space: "DesignSpace | DesignBounds", *, n_constraints: int = 0) -> None:
        space = space if isinstance(space, DesignSpace) else DesignSpace(space)
        super().__init__(n_var=space.n_var, n_obj=3, n_ieq_constr=n_constraints, xl=space.lower, xu=space.upper)
