"""A study as a pymoo problem: any of pymoo's algorithms can drive the workbench.

``pymoo.optimize.minimize(wb.Problem(study), NSGA2(pop_size=8), ("n_gen", 2))`` evaluates each
population by the study's own evaluator, at its search fidelity: the same objectives (F1 in the
study's comfort measure, F2 in its load-factor convention, F3 in mm), the same conditions and
aggregation, and the study's constraints as pymoo's ``G`` (g <= 0 feasible). Nothing is archived;
``workbench.optimize.run_study`` is the archived, resumable study.
"""

from __future__ import annotations

import numpy as np

from workbench.nsga import SuspensionProblem
from workbench.studyeval import make_evaluator
from workbench.constraints import violations
from workbench.study import Study


class Problem(SuspensionProblem):
    """pymoo problem of a study: ``n_var`` its design space's variables within their bounds, three
    objectives, one inequality per constraint.

    Parameters
    ----------
    study : Study
        From :func:`workbench.study.load_study`.
    pool : optional
        A :mod:`workbench.parallel` executor for each population (default serial).

    Attributes
    ----------
    study : Study
    evaluations : int
        Designs evaluated so far.
    wall_time : float
        Seconds spent in the study's evaluator so far.
    """

    def __init__(self, study: Study, *, pool=None) -> None:
        super().__init__(study.space, n_constraints=len(study.constraints))
        self.study = study
        self._batch = make_evaluator(study, pool=pool)
        self.evaluations, self.wall_time = 0, 0.0

    def _evaluate(self, X, out, *args, **kwargs) -> None:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        F, _, rms, per_design = self._batch(X)
        self.evaluations += len(X)
        self.wall_time += per_design * len(X)
        out["F"] = F
        if self.study.constraints:
            out["G"] = np.array([violations(self.study.constraints, r["constraints"]) for r in rms])
