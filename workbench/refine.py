"""Ipopt refinement of a Pareto front: ε-constraint problems with exact derivatives.

For a front point x0 the workbench solves, by Ipopt through ``casadi.nlpsol``,

    minimise  F_a(x)   subject to  F_b(x) ≤ ε_b,  F_c(x) ≤ ε_c,  lower ≤ x ≤ upper,

with (a, b, c) = (F1, F2, F3) by default (``minimise`` picks another ordering) and ε the
objectives of x0. The objectives are the frequency-domain expressions of the CasADi model
(F3 as ``F3_smooth``), with gradients by algorithmic differentiation; Ipopt uses a limited-memory
quasi-Newton Hessian. Variables are scaled to the unit box and each objective by its value at
x_R, so that every quantity Ipopt sees is of order one.

The constraint multipliers are the local slopes of the front: ∂F_a*/∂ε_k = −λ_k (in objective
units), what one buys in F_a per unit of F_b or per millimetre of stroke. The sensitivity of
the optimal design to ε is measured by re-solving at ε_k(1 + δ), warm-started, with δ = 0.1 %:
F_a*(ε) is only piecewise smooth (design bounds become active as ε moves), and a small step
stays within one active set.

Each refined design and its start are then re-evaluated with R time-domain realizations on the
same roads (common random numbers), so the comparison is paired: the refined design
*dominates its start* when its mean F_a is lower and, for F_b and F_c, the 95 % confidence
interval of the paired difference (refined − start) reaches zero or below (no worse beyond
the realization noise).

An infeasible ε or a failed solve is recorded with Ipopt's status and an explanation, and
skipped: never a crash, never a silent point.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from workbench.comfort import COMFORT_KEYS
from workbench.defaults import REALIZATIONS, SEED
from workbench.errors import InputError, require_int
from workbench.evaluation import evaluate, mean_confidence, time_quantity
from workbench.nlp import MEAN_SCALE, casadi_equivalent_objectives, casadi_objectives
from workbench.objectives import OBJECTIVE_UNITS, OBJECTIVES
from workbench.constraints import is_feasible
from workbench.defaults import INITIAL
from workbench.settings import TimeFidelity
from workbench.study import Study
from workbench.vehicle import DESIGN_NAMES, ELEMENT_FIELDS

#: Step (fraction of each range) of the central differences of the equivalent-linear model in a correction.
MODEL_STEP = 1e-4
#: casadi_objectives outputs [F1, F2, F3_smooth, F3]: the rows used for each objective in the NLP.
_NLP_ROW = {"F1": 0, "F2": 1, "F3": 2}
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass
class RefinedPoint:
    """One ε-constraint refinement, with its paired time-domain verification."""

    index: int
    start: np.ndarray
    epsilon: dict
    status: str
    success: bool
    explanation: str
    iterations: int
    solve_time: float
    refined: np.ndarray | None = None
    frequency_start: dict = field(default_factory=dict)
    frequency_refined: dict = field(default_factory=dict)
    multipliers: dict = field(default_factory=dict)
    trade_off: dict = field(default_factory=dict)
    design_sensitivity: dict = field(default_factory=dict)
    time_start: dict = field(default_factory=dict)
    time_refined: dict = field(default_factory=dict)
    paired_difference: dict = field(default_factory=dict)
    dominates_start: bool | None = None
    names: tuple[str, ...] = DESIGN_NAMES  # the design variables (the study's space)
    equivalent: bool = False  # refined on the equivalent-linear car's objectives (a nonlinear vehicle)
    constraints_refined: dict = field(default_factory=dict)  # the study's constrained quantities, time domain
    meets_constraints: bool | None = None  # whether the refined design meets them (None: no constraints)

    def to_dict(self) -> dict:
        d = lambda x: None if x is None else dict(zip(self.names, map(float, x)))  # noqa: E731
        return {"index": self.index, "start_design": d(self.start), "refined_design": d(self.refined),
                "epsilon": self.epsilon, "status": self.status, "success": self.success,
                "explanation": self.explanation, "iterations": self.iterations, "solve_time_s": self.solve_time,
                "multipliers": self.multipliers, "trade_off": self.trade_off,
                "design_sensitivity": self.design_sensitivity,
                "frequency_objectives": {"start": self.frequency_start, "refined": self.frequency_refined},
                "time_objectives": {"start": self.time_start, "refined": self.time_refined,
                                    "paired_difference": self.paired_difference},
                "dominates_start": self.dominates_start, "objectives_refined_on":
                    "equivalent-linear car (frequency domain)" if self.equivalent else "frequency domain",
                "constraints_refined": self.constraints_refined, "meets_constraints": self.meets_constraints}


@dataclass
class Refinement:
    """The refined points of a front, with the settings of their verification.

    Attributes
    ----------
    points : list of RefinedPoint
    minimise : str; the objective Ipopt minimised
    realizations : int; time-domain realizations of the paired check
    front_F : ndarray, shape (n, 3); the front that was refined (search fidelity)
    """

    points: list[RefinedPoint]
    minimise: str
    realizations: int
    front_F: np.ndarray

    @property
    def dominating_fraction(self) -> float:
        """Fraction of the verified refined points that dominate their start."""
        checked = [p.dominates_start for p in self.points if p.dominates_start is not None]
        return sum(map(bool, checked)) / max(1, len(checked))

    def to_dict(self) -> dict:
        """The content of ``refined.json``."""
        return {"minimise": self.minimise, "realizations": self.realizations,
                "points": [p.to_dict() for p in self.points], "dominating_fraction": self.dominating_fraction}


class EpsilonConstraint:
    """One Ipopt solver for ``minimise F_a s.t. F_b ≤ ε_b, F_c ≤ ε_c`` over the design box."""

    def __init__(self, study: Study, *, minimise: str = "F1", max_iter: int = 200, tol: float = 1e-8,
                 trust_region: float | None = None, jit: bool | None = None) -> None:
        if trust_region is not None and not 0.0 < trust_region <= 1.0:
            raise InputError("trust_region", trust_region, "a fraction of each variable's range in (0, 1], or None")
        self.trust_region = trust_region
        if minimise not in OBJECTIVES:
            raise InputError("minimise", minimise, "one of F1, F2, F3")
        study.road.require_stationary("for Ipopt refinement (its CasADi objectives are frequency-domain)")
        if study.mission is not None:
            raise InputError("condition", f"{len(study.mission.conditions)} [[condition]] tables", "a study without "
                             "operating conditions for Ipopt refinement (its CasADi objectives are one road's)")
        if study.vehicle.payload:
            raise InputError("vehicle.payload", [p.to_dict() for p in study.vehicle.payload], "none for Ipopt "
                             "refinement (its CasADi objectives take the unladen static loads)")
        if study.comfort != "a_w":
            raise InputError("objectives.comfort", study.comfort, "'a_w' for Ipopt refinement (the CasADi objectives "
                             "carry the band-method F1 only)")
        if study.space.controller is not None:
            raise InputError("controller", study.space.controller.law, "no [controller] for Ipopt refinement (its "
                             "CasADi objectives are the passive car's; the bound, 'workbench bound', is the "
                             "controlled car's optimum)")
        space = study.space
        self.equivalent = not study.vehicle.is_linear or space.has_vehicle_variables
        if self.equivalent and not space.elements_only:
            raise InputError("design.bounds", [v[0] for v in space.vehicle_variables if v[0] not in ELEMENT_FIELDS],
                             "vehicle variables among the nonlinear elements only for Ipopt refinement (the "
                             "CasADi objectives take the linear model as a fixed parameter)")
        self.study = study
        self.minimise = minimise
        self.constrained = tuple(n for n in OBJECTIVES if n != minimise)
        lo, hi = space.lower, space.upper
        self.lo, self.hi = lo, hi
        n = space.n_var
        y = ca.MX.sym("y", n)
        if self.equivalent:  # the equivalent-linear car: its fixed point joins the NLP as equality constraints
            self.fun = casadi_equivalent_objectives(study.road, study.vehicle, conventions=study.conventions,
                                                    variables=tuple(v[0] for v in space.vehicle_variables), jit=jit)
            aux = ca.MX.sym("aux", 16)  # k_eq/k, c_eq/c per corner, the mean state / MEAN_SCALE
            F, R = self.fun(lo + y * (hi - lo), aux[:4], aux[4:8], aux[8:])
            w, n_aux = ca.vertcat(y, aux), 16
        else:
            self.fun = casadi_objectives(study.road, study.vehicle, conventions=study.conventions, jit=jit)
            F, R, w, n_aux = self.fun(lo + y * (hi - lo)), ca.MX(0, 1), y, 0
        self.n_aux = n_aux
        self.scale = np.array([self.objectives(study.reference_vector)[k] for k in ("F1", "F2", "F3_smooth")])
        rows = [_NLP_ROW[name] for name in (minimise, *self.constrained)]
        # Parameters: the scaled ε of the two constrained objectives, then (the nonlinear car) the first-order
        # correction of each NLP objective to the time domain at the start y0: offset (3), gradient (3 × n)
        # and y0 (n), all scaled (see refine_front).
        self.n_correction = 3 + 4 * n if self.equivalent else 0
        p = ca.MX.sym("p", 2 + self.n_correction)
        model = [F[r] / self.scale[r] for r in rows]
        if self.equivalent:
            offset, grad, y0 = p[2:5], ca.reshape(p[5:5 + 3 * n], 3, n), p[5 + 3 * n:]
            model = [model[k] + offset[k] + ca.dot(grad[k, :].T, y - y0) for k in range(3)]
        f = model[0]
        g = ca.vertcat(model[1] - p[0], model[2] - p[1], R)
        opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.print_level": 0, "print_time": False,
                "ipopt.max_iter": max_iter, "ipopt.tol": tol, "ipopt.acceptable_tol": 1e-6,
                "ipopt.mu_strategy": "adaptive", "ipopt.sb": "yes"}
        self.solver = ca.nlpsol("refine", "ipopt", {"x": w, "p": p, "f": f, "g": g}, opts)
        self.rows = rows
        # bounds of the fixed point's variables: equivalent elements between 1 % and 100× the design's, a
        # settled body within ±0.5 m
        self.aux_bounds = (np.r_[np.full(8, 0.01), np.full(8, -50.0)], np.r_[np.full(8, 100.0), np.full(8, 50.0)])

    def fixed_point(self, x: np.ndarray) -> np.ndarray:
        """The equivalent linearization's state at design vector ``x`` (16: k_eq/k, c_eq/c, μ/MEAN_SCALE),
        by the iteration of :func:`workbench.equivalent.equivalent_linearization`."""
        from workbench.equivalent import equivalent_linearization
        from workbench.model import system_matrices
        x = np.asarray(x, dtype=float)
        vehicle = self.study.space.vehicle_of(x, self.study.vehicle)
        eq = equivalent_linearization(system_matrices(x[:6], vehicle), self.study.road, vehicle)
        k = x[[2, 2, 4, 4]]
        c = x[[3, 3, 5, 5]]
        return np.r_[eq.k_eq[0] / k, eq.c_eq[0] / c, eq.mean_state[0] / MEAN_SCALE]

    def objectives(self, x: np.ndarray) -> dict:
        """The NLP's objectives at design vector ``x`` (at the equivalent linearization's fixed point)."""
        x = np.asarray(x, dtype=float)
        if self.equivalent:
            aux = self.fixed_point(x)
            v = np.asarray(self.fun(x, aux[:4], aux[4:8], aux[8:])[0]).ravel()
        else:
            v = np.asarray(self.fun(x)).ravel()
        return {"F1": float(v[0]), "F2": float(v[1]), "F3_smooth": float(v[2]), "F3": float(v[3])}

    def scaled(self, x: np.ndarray) -> np.ndarray:
        """A design vector in the unit box of the NLP's variables."""
        return np.clip((np.asarray(x, dtype=float) - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    def correction(self, x0: np.ndarray, truth: np.ndarray, truth_gradient: np.ndarray) -> np.ndarray:
        """The first-order correction of the NLP's objectives to ``truth`` at ``x0``: the parameters that
        make the corrected model equal ``truth`` (F1, F2, F3 in objective units, shape (3,)) and its
        gradient ``truth_gradient`` (3, n; per unit of each scaled variable) there.

        The model's own gradient along its fixed point comes from central differences of
        :meth:`objectives` (step MODEL_STEP of each range): a CasADi Jacobian would compile more C
        code (tens of seconds), and the differences are accurate to about 1e-5, far below the
        time-domain gradient's noise."""
        x0 = np.asarray(x0, dtype=float)
        y0 = self.scaled(x0)
        n = y0.size
        keys = ("F1", "F2", "F3_smooth")
        at = lambda y: np.array([self.objectives(self.lo + y * (self.hi - self.lo))[k] for k in keys])  # noqa: E731
        value = at(y0)
        model_gradient = np.empty((3, n))
        for j in range(n):
            h = MODEL_STEP if y0[j] + MODEL_STEP <= 1.0 and y0[j] - MODEL_STEP >= 0.0 else MODEL_STEP / 10
            e = np.zeros(n)
            e[j] = h
            model_gradient[:, j] = (at(y0 + e) - at(y0 - e)) / (2 * h)
        order = [OBJECTIVES.index(name) for name in (self.minimise, *self.constrained)]
        s = self.scale[[_NLP_ROW[name] for name in (self.minimise, *self.constrained)]]
        offset = (np.asarray(truth)[order] - value[order]) / s
        grad = (np.asarray(truth_gradient)[order] - model_gradient[order]) / s[:, None]
        return np.r_[offset, grad.ravel(order="F"), y0]

    def solve(self, x0: np.ndarray, epsilon: np.ndarray, correction: np.ndarray | None = None,
              center: np.ndarray | None = None) -> dict:
        """Solve from ``x0`` with ε (objective units, order of ``self.constrained``); for the nonlinear
        car with ``correction`` (:meth:`correction`; none: the equivalent-linear model alone). The trust
        region, if any, is centred on ``center`` (default ``x0``)."""
        y0 = self.scaled(x0)
        yc = y0 if center is None else self.scaled(center)
        p = np.asarray(epsilon, dtype=float) / self.scale[self.rows[1:]]
        if self.n_correction:
            p = np.r_[p, np.zeros(self.n_correction - y0.size), y0] if correction is None else np.r_[p, correction]
        n = y0.size
        lbx, ubx, w0 = np.zeros(n), np.ones(n), y0
        if self.trust_region is not None:  # stay where the model was built: at most this far from x0
            lbx, ubx = np.maximum(lbx, yc - self.trust_region), np.minimum(ubx, yc + self.trust_region)
        lbg, ubg = np.r_[-np.inf, -np.inf, np.zeros(self.n_aux)], np.zeros(2 + self.n_aux)
        t0 = time.perf_counter()
        if self.n_aux:  # start on the fixed point of x0: a feasible start for the equality constraints
            w0 = np.r_[y0, self.fixed_point(x0)]
            lbx, ubx = np.r_[lbx, self.aux_bounds[0]], np.r_[ubx, self.aux_bounds[1]]
        try:
            sol = self.solver(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            stats = self.solver.stats()
            status = stats.get("return_status", "unknown")
        except RuntimeError as exc:  # Ipopt or CasADi failed outright
            return {"status": f"error: {exc}".splitlines()[0], "success": False, "time": time.perf_counter() - t0,
                    "iterations": 0, "x": None, "lam": None}
        elapsed = time.perf_counter() - t0
        y = np.clip(np.asarray(sol["x"]).ravel()[:n], 0.0, 1.0)  # Ipopt relaxes bounds by ~1e-8
        lam = np.asarray(sol["lam_g"]).ravel()[:2]
        # ∂F_a*/∂ε_k = −λ_k · s_a / s_k (multipliers of the scaled problem back to objective units)
        slopes = -lam * self.scale[self.rows[0]] / self.scale[self.rows[1:]]
        return {"status": status, "success": status in SUCCESS, "time": elapsed,
                "iterations": int(stats.get("iter_count", 0)), "x": self.lo + y * (self.hi - self.lo),
                "lam": lam, "slopes": slopes}


def _explain(status: str) -> str:
    if status == "Infeasible_Problem_Detected":
        return "ε infeasible: no design within the bounds meets both constraints"
    if status == "Maximum_Iterations_Exceeded":
        return "Ipopt did not converge within the iteration limit"
    if status.startswith("error"):
        return "the solver failed: " + status
    if status in SUCCESS:
        return "converged"
    return f"Ipopt stopped with status {status}"


#: The nonlinear car's refinement: a trust region of this fraction of each variable's range around
#: the start, where the first-order correction holds, and the step of its time-domain gradient.
NONLINEAR_TRUST_REGION = 0.1
CORRECTION_STEP = 0.02


def refine_front(study: Study, front_X: np.ndarray, front_F: np.ndarray | None = None, *, points: int = 5,
                 minimise: str = "F1", realizations: int = REALIZATIONS, seed: int = SEED, sensitivity_step: float = 1e-3,
                 trust_region: float | None = None, jit: bool | None = None, log=None) -> Refinement:
    """Refine ``points`` front designs (spread along the front) and verify them in the time domain.

    ``front_F`` (the front's objectives at the search fidelity) is carried into the result for
    the figure; it does not change the refinement.

    For the nonlinear car the equivalent-linear objectives are corrected to first order to the
    nonlinear time domain at each start (model management: the corrected model has the time
    domain's values and gradients there, by forward differences of step CORRECTION_STEP of each
    range on common random numbers, seed + 1000 so that the check's roads stay unseen), ε is the
    start's time-domain objectives, and the solve stays within ``trust_region`` (default
    NONLINEAR_TRUST_REGION) of the start. ``jit``: compile the CasADi objectives to C (default: when a
    compiler is present; it pays from a few solves on, after tens of seconds of compilation).
    """
    points = require_int("points", points, 1)
    realizations = require_int("realizations", realizations, 2)
    front_X = np.atleast_2d(np.asarray(front_X, dtype=float))
    problem = EpsilonConstraint(study, minimise=minimise, trust_region=trust_region, jit=jit)
    if problem.equivalent and trust_region is None:
        problem.trust_region = NONLINEAR_TRUST_REGION
    order = np.argsort([problem.objectives(x)[minimise] for x in front_X], kind="stable")
    picks = order[np.unique(np.round(np.linspace(0, len(order) - 1, min(points, len(order)))).astype(int))]
    results: list[RefinedPoint] = []
    for index in picks:
        x0 = front_X[index]
        start = problem.objectives(x0)
        eps_names = problem.constrained
        correction = None
        if problem.equivalent:  # ε and the model from the nonlinear time domain at x0
            truth, gradient = _time_gradient(study, problem, x0, realizations=realizations, seed=seed + 1000)
            correction = problem.correction(x0, truth, gradient)
            eps = np.array([truth[OBJECTIVES.index(n)] for n in eps_names])
            eps_keys = [f"{n}_time" for n in eps_names]
        else:
            eps = np.array([start["F3_smooth"] if n == "F3" else start[n] for n in eps_names])
            eps_keys = [n + ("_smooth" if n == "F3" else "") for n in eps_names]
        sol = problem.solve(x0, eps, correction)
        point = RefinedPoint(int(index), x0, {k: float(e) for k, e in zip(eps_keys, eps)},
                             sol["status"], sol["success"], _explain(sol["status"]), sol["iterations"], sol["time"],
                             frequency_start=start, names=study.space.names, equivalent=problem.equivalent)
        if log:
            log(f"point {index}: {sol['status']} in {sol['iterations']} iterations, {sol['time']:.2f} s")
        if sol["success"]:
            point.refined = sol["x"]
            point.frequency_refined = problem.objectives(sol["x"])
            point.multipliers = {n: float(v) for n, v in zip(eps_names, sol["lam"])}
            units = OBJECTIVE_UNITS
            point.trade_off = {f"d{minimise}_d{n}": float(s) for n, s in zip(eps_names, sol["slopes"])}
            point.trade_off["units"] = {f"d{minimise}_d{n}": f"{units[minimise]} per {units[n]}" for n in eps_names}
            for k, n in enumerate(eps_names):
                bumped = eps.copy()
                bumped[k] *= 1.0 + sensitivity_step
                re = problem.solve(sol["x"], bumped, correction, center=x0)
                if re["success"]:
                    dx = (re["x"] - sol["x"]) / (eps[k] * sensitivity_step)
                    point.design_sensitivity[f"d_design_d{n}"] = dict(zip(study.space.names, map(float, dx)))
                else:
                    point.design_sensitivity[f"d_design_d{n}"] = f"not available: {re['status']}"
        results.append(point)
    _verify_in_time(study, results, minimise=minimise, realizations=realizations, seed=seed)
    F = np.empty((0, 3)) if front_F is None else np.atleast_2d(np.asarray(front_F, dtype=float))
    return Refinement(results, minimise, realizations, F)


def _time_gradient(study: Study, problem: EpsilonConstraint, x0: np.ndarray, *, realizations: int,
                   seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Time-domain F1, F2, F3 at x0 (3,) and their forward-difference gradient per unit of each scaled
    variable (3, n), on common random numbers (the same roads for every design)."""
    y0 = problem.scaled(x0)
    n = y0.size
    step = np.where(y0 + CORRECTION_STEP <= 1.0, CORRECTION_STEP, -CORRECTION_STEP)  # inside the box
    Y = np.vstack([y0, y0 + np.diag(step)])
    X = problem.lo + Y * (problem.hi - problem.lo)
    X6, vehicles = study.space.split(X, study.vehicle)
    ev = evaluate(X6, road=study.road, vehicle=vehicles, fidelity=_time_fidelity(study, realizations, seed),
                  conventions=study.conventions)
    F = ev.objectives()
    return F[0], ((F[1:] - F[0]) / step[:, None]).T.reshape(3, n)


def _time_fidelity(study: Study, realizations: int, seed: int) -> TimeFidelity:
    """The time method of a refinement's checks: the study's start, on ``realizations`` roads from ``seed``."""
    return TimeFidelity(realizations=realizations, seed=seed, initial=study.fidelity.get("initial", INITIAL))


def _verify_in_time(study: Study, points: list[RefinedPoint], *, minimise: str, realizations: int,
                    seed: int) -> None:
    ok = [p for p in points if p.refined is not None]
    if not ok:
        return
    X = np.concatenate([np.stack([p.start for p in ok]), np.stack([p.refined for p in ok])])
    X, vehicles = study.space.split(X, study.vehicle)  # the nonlinear car in the time domain, where it is one
    quantities = sorted({c.quantity for c in study.constraints})
    ev = evaluate(X, road=study.road, vehicle=vehicles, fidelity=_time_fidelity(study, realizations, seed),
                  conventions=study.conventions, comfort=any(q in COMFORT_KEYS for q in quantities))
    per = np.stack([getattr(ev.metrics, study.conventions.field(n)) for n in OBJECTIVES], axis=-1)  # (2n, R, 3)
    n = len(ok)
    for i, p in enumerate(ok):
        mean, half = mean_confidence(per[n + i] - per[i])  # paired: the same roads
        p.time_start = dict(zip(OBJECTIVES, map(float, per[i].mean(axis=0))))
        p.time_refined = dict(zip(OBJECTIVES, map(float, per[n + i].mean(axis=0))))
        p.paired_difference = {name: {"mean": float(mean[j]), "ci95": [float(mean[j] - half[j]),
                                                                      float(mean[j] + half[j])]}
                               for j, name in enumerate(OBJECTIVES)}
        a = OBJECTIVES.index(minimise)
        others = [j for j in range(3) if j != a]
        p.dominates_start = bool(mean[a] < 0 and all(mean[j] - half[j] <= 0 for j in others))
        if study.constraints:  # Ipopt does not see them: say whether the refined design still meets them
            F = ev.objectives()
            values = {q: time_quantity(ev, F, q, n + i) for q in quantities}
            p.constraints_refined = {**values, "limits": {c.quantity: f"{c.op} {c.limit:g}" for c in study.constraints}}
            p.meets_constraints = is_feasible(study.constraints, values)
