"""Ipopt refinement: multipliers are the front's slopes, failures are recorded, the paper front improves."""

import json
import subprocess
import sys

import numpy as np
import pytest

from workbench.refine import EpsilonConstraint
from workbench.study import load_study
from workbench.vehicle import Design

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def problem():
    return EpsilonConstraint(load_study(ROOT / "studies" / "paper.toml"))


def test_multipliers_are_the_slopes_of_the_optimal_objective(problem):
    # Acceptance: ∂F1*/∂ε_k = −λ_k agrees with the finite-difference slope of the optimal F1 to 5 %.
    # F1*(ε) is only piecewise smooth: here a design bound becomes active when ε2 moves by about 1 %
    # (at δ = 2 % the quotient is −27.8, at 0.5 % −12.9, at 0.1 % −12.1, against λ = −12.04). So the
    # central difference uses δ = 0.1 % of ε, inside one active set; the solves converge to 1e-8
    # (scaled), which puts the quotient's rounding near 1e-5 relative, far below 5 %.
    x0 = Design(9000, 180, 12000, 2200, 11000, 2000).to_array()
    start = problem.objectives(x0)
    eps = np.array([start["F2"], start["F3_smooth"]])
    base = problem.solve(x0, eps)
    assert base["success"], base["status"]
    for k in range(2):
        h = 0.001 * eps[k]
        up, down = eps.copy(), eps.copy()
        up[k] += h
        down[k] -= h
        f_up = problem.objectives(problem.solve(base["x"], up)["x"])["F1"]
        f_down = problem.objectives(problem.solve(base["x"], down)["x"])["F1"]
        fd = (f_up - f_down) / (2 * h)
        assert fd < 0  # relaxing a constraint buys comfort
        assert abs(base["slopes"][k] - fd) <= 0.05 * abs(fd), (k, base["slopes"][k], fd)


def test_refined_point_satisfies_its_constraints_and_improves(problem):
    x0 = Design(9000, 180, 12000, 2200, 11000, 2000).to_array()
    start = problem.objectives(x0)
    sol = problem.solve(x0, np.array([start["F2"], start["F3_smooth"]]))
    new = problem.objectives(sol["x"])
    assert new["F1"] < start["F1"]
    # Constraints hold to Ipopt's tolerance (1e-8 on the scaled problem).
    assert new["F2"] <= start["F2"] * (1 + 1e-6) and new["F3_smooth"] <= start["F3_smooth"] * (1 + 1e-6)
    lo, hi = problem.lo, problem.hi
    assert np.all(sol["x"] >= lo - 1e-9) and np.all(sol["x"] <= hi + 1e-9)


def test_infeasible_epsilon_is_recorded_not_raised(problem):
    sol = problem.solve(Design().to_array(), np.array([0.01, 1.0]))  # F2 <= 0.01 is out of reach
    assert not sol["success"] and sol["status"] == "Infeasible_Problem_Detected"


def test_other_orderings():
    p = EpsilonConstraint(load_study(ROOT / "studies" / "paper.toml"), minimise="F2")
    x0 = Design().to_array()
    start = p.objectives(x0)
    sol = p.solve(x0, np.array([start["F1"], start["F3_smooth"]]))
    assert sol["success"] and p.objectives(sol["x"])["F2"] < start["F2"]


def test_refine_the_paper_front(paper_run):
    out, _ = paper_run
    proc = subprocess.run([sys.executable, "-m", "workbench", "refine", str(out), "--points", "5", "--json"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    points = data["points"]
    assert len(points) == 5
    for p in points:
        for key in ("start_design", "refined_design", "epsilon", "status", "multipliers", "frequency_objectives",
                    "time_objectives", "dominates_start"):
            assert key in p
        # Converged within the iteration limit, and the refined design meets its ε constraints in the
        # objectives Ipopt saw (1e-6 relative: Ipopt's acceptable tolerance on the scaled problem).
        assert p["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and p["iterations"] < 200
        refined = p["frequency_objectives"]["refined"]
        for name, eps in p["epsilon"].items():
            assert refined[name] <= eps * (1 + 1e-6), (name, refined[name], eps)
    # Acceptance: at least 80 % of the refined points dominate their start in the paired check.
    assert data["dominating_fraction"] >= 0.8
    for name in ("refined.csv", "refined.json", "refined.png"):
        assert (out / name).exists()
    report = (out / "report.md").read_text()
    assert report.count("## Ipopt refinement") == 1


def test_refine_rejects_a_folder_without_a_study(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "workbench", "refine", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "STUDY_OUT_DIR" in proc.stderr
