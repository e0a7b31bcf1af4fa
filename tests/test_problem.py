"""wb.Problem: a study as a pymoo Problem that pymoo's own algorithms drive."""

import numpy as np
import pytest
from pymoo.algorithms.moo.age import AGEMOEA
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.optimize import minimize

import workbench as wb
from workbench.frequency import frequency_evaluate

STUDY = """
[study]
name = "pymoo"
[road]
duration = 10.0
[fidelity]
method = "frequency"
[optimizer]
population = 8
generations = 2
seed = 5
{constraints}
"""


def study(tmp_path, constraints=""):
    p = tmp_path / "s.toml"
    p.write_text(STUDY.format(constraints=constraints))
    return wb.load_study(p)


@pytest.mark.parametrize("algorithm", [NSGA2(pop_size=8), AGEMOEA(pop_size=8)], ids=["NSGA2", "AGEMOEA"])
def test_pymoo_minimize_drives_a_study(tmp_path, algorithm):
    s = study(tmp_path)
    problem = wb.Problem(s)
    res = minimize(problem, algorithm, ("n_gen", 2), seed=1, verbose=False)
    assert problem.n_var == 6 and problem.n_obj == 3
    assert problem.evaluations == 16  # two generations of eight, nothing evaluated twice
    X = np.atleast_2d(res.X)
    assert np.all((X >= s.space.lower) & (X <= s.space.upper))
    # A second route to the same numbers: the frequency-domain engine called directly on the study's road.
    # Both run the same arithmetic on the same designs, so they agree to rounding (1e-12 relative).
    direct = frequency_evaluate(X, road=s.road, discretisation=s.fidelity["discretisation"]).objectives()
    np.testing.assert_allclose(np.atleast_2d(res.F), direct, rtol=1e-12)


def test_constraints_reach_pymoo_as_g(tmp_path):
    s = study(tmp_path, '[constraints]\nF3 = "<= 30"')
    problem = wb.Problem(s)
    assert problem.n_ieq_constr == 1
    X = np.array([s.reference_vector, s.space.lower])
    out = problem.evaluate(X, return_values_of=["F", "G"], return_as_dictionary=True)
    # g = (F3 - 30 mm) / 30 mm: pymoo's convention, feasible where g <= 0, scaled by the limit so that
    # constraints of other units weigh alike (workbench.constraints.Constraint); rounding only, as above.
    np.testing.assert_allclose(out["G"][:, 0], (out["F"][:, 2] - 30.0) / 30.0, rtol=1e-12)
    assert out["G"][0, 0] < 0 < out["G"][1, 0]  # x_R meets 30 mm, the softest corner of the box does not
