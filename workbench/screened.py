"""GP-screened NSGA-II: the surrogate loop of a study with ``[surrogate] enabled``.

Each round fits a Gaussian process per objective (and per constrained quantity) to the designs
simulated so far, over the frequency-domain trend when the study asks for one, runs NSGA-II on the
GP means for ``screening_generations``, and simulates the ``infill`` candidates of largest expected
hypervolume gain (:func:`surrogates.screening.select_infill`) until the ``budget`` is spent. With
``enabled = "auto"`` the first population and one screening round are measured and the faster study
predicted (:mod:`workbench.switch`) is run (:func:`surrogate_choice`).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pymoo.core.problem import Problem

from workbench.archive import Archive, Record
from workbench.defaults import INITIAL
from workbench.indicators import hypervolume, non_dominated
from workbench.nsga import PaperVariation, SuspensionProblem
from workbench.study import Study, linear_counterpart
from workbench.switch import FirstRound, decision as switch_decision
from workbench.studyeval import (
    ArchivedEvaluator, EvaluationCounter, constraint_violations, study_frequency_objectives, time_engine,
)


def surrogate_trend(study: Study) -> "Callable[[np.ndarray], np.ndarray] | None":
    """The trend of a screened study's GPs, X (n, n_var) -> (n, 3), or None (``surrogate.trend = 'none'``):
    the frequency-domain objectives of the study (``'frequency'``) or of its linear counterpart
    (``'linear'``) on the random part of the study's road, or of each condition's (events have no
    frequency domain), on every ``trend_line_step``-th line; the same at training and prediction, so
    that the GP stays consistent (and :mod:`workbench.sobol` predicts as the study did)."""
    sur = study.surrogate
    if sur["trend"] == "none":
        return None
    trend_study = study if sur["trend"] == "frequency" else linear_counterpart(study)
    columns = [study.space.names.index(n) for n in trend_study.space.names]
    return lambda X: study_frequency_objectives(trend_study, np.asarray(X)[:, columns], line_step=sur["trend_line_step"])


def surrogate_choice(study: Study, archive: Archive, log: Callable[[str], None]):
    """``(screened, decide, decision)``: whether to start the screened loop, the auto switch's callback
    for it (None unless the choice is still to make) and a decision already archived by an earlier run
    of the same study (a resume keeps it), else None."""
    mode = study.surrogate_mode
    if mode != "auto":
        return mode == "on", None, None
    stored = archive.meta("surrogate_decision")
    if stored is not None:
        decision = {**json.loads(stored), "from_archive": True}
        log(f"surrogate auto: the archived choice, {decision['choice']} (predicted "
            f"{decision['predicted_wall_s']['plain']:.3g} s plain, {decision['predicted_wall_s']['screened']:.3g} s "
            "screened)")
        return decision["choice"] == "screened", None, decision

    def decide(m: FirstRound) -> bool:
        decide.decision = d = switch_decision(study, m, time_engine(study, {"initial": study.fidelity.get("initial", INITIAL)}))
        archive.set_meta("surrogate_decision", json.dumps(d))
        t = d["predicted_wall_s"]
        log(f"surrogate auto: {m.seconds_per_design * 1e3:.3g} ms per design, first screening round "
            f"{m.gp_fit + m.screening + m.trend_per_design * m.trended:.3g} s: predicted {t['plain']:.3g} s plain "
            f"against {t['screened']:.3g} s screened: {d['choice']}")
        return d["choice"] == "screened"
    decide.decision = None
    return True, decide, None


class ScreeningProblem(Problem):
    """The problem NSGA-II screens candidates on: the objective GPs' lower confidence bounds (``kappa``
    standard deviations below the mean) and, with constraints, the constraint GPs' predicted violations."""

    def __init__(self, state: "_LoopState", model, constraint_model) -> None:
        space = state.problem
        super().__init__(n_var=space.n_var, n_obj=3, n_ieq_constr=len(state.quantities), xl=space.xl, xu=space.xu)
        self.state, self.model, self.constraint_model = state, model, constraint_model

    def _evaluate(self, Xc, out, *args, **kwargs):
        from surrogates.screening import lower_confidence_bound
        state = self.state
        mean, std = self.model.predict(Xc, trend=state.trend(Xc))
        state.counter.surrogate_predictions += len(Xc)
        out["F"] = lower_confidence_bound(mean, std, state.study.surrogate["kappa"])
        if state.quantities:
            out["G"] = state.predicted_violations(self.constraint_model, Xc)


@dataclass
class _LoopState:
    """What the surrogate loop keeps between its rounds: the simulated designs, the GPs and the trend of
    every simulated design (computed once each), with the time each part takes (``counter.timing``)."""

    study: Study
    evaluate_opt: ArchivedEvaluator
    counter: EvaluationCounter
    problem: SuspensionProblem
    study_trend: "Callable[[np.ndarray], np.ndarray] | None"
    quantities: list[str]
    evaluated: list[Record] = field(default_factory=list)
    model: object = None  # the objectives' SurrogateModel
    constraint_model: object = None  # the constrained quantities' SurrogateModel
    estimated_at: int = 0  # the designs at the last estimate of the hyper-parameters
    known_trend: dict = field(default_factory=dict)  # design bytes -> trend (3,)

    def trend(self, X: np.ndarray, *, keep: bool = False) -> np.ndarray | None:
        """The trend at X (n, 3), or None without one; ``keep`` remembers it (simulated designs)."""
        if self.study_trend is None:
            return None
        t0 = time.perf_counter()
        keys = [x.tobytes() for x in X]
        new = [i for i, key in enumerate(keys) if key not in self.known_trend]
        values = np.array([self.known_trend.get(key, np.full(3, np.nan)) for key in keys]).reshape(len(X), 3)
        if new:
            self.counter.trend_frequency += len(new)
            values[new] = self.study_trend(X[new])
            if keep:
                self.known_trend.update((keys[i], values[i]) for i in new)
        self.counter.timing["trend"] += time.perf_counter() - t0
        return values

    def simulate(self, X: np.ndarray, generation: int) -> list[Record]:
        """Simulate (or look up) X at the study's fidelity and add them to the simulated designs."""
        t0 = time.perf_counter()
        out = self.evaluate_opt(X, generation=generation, purpose="optimisation")
        self.counter.timing["simulation"] += time.perf_counter() - t0
        self.evaluated.extend(out)
        return out

    def fit(self, iteration: int, X: np.ndarray, Y: np.ndarray, var, T) -> None:
        """Fit the objective GPs (and the constraint GPs) to the simulated designs."""
        from surrogates.gp import SurrogateModel  # scikit-learn: imported only by surrogate studies
        opt, sur = self.study.optimizer, self.study.surrogate
        t0 = time.perf_counter()
        # With surrogate.warm_start each GP's hyper-parameters start from the previous iteration's:
        # the likelihood moves little when a few designs are added, so its optimiser stops sooner.
        warm = sur["warm_start"]
        # Re-estimate the hyper-parameters once the designs have grown by refit_growth since the last
        # estimate; in between, condition on every design with the last ones (one Cholesky per GP).
        estimate = self.model is None or len(X) >= (1.0 + sur["refit_growth"]) * self.estimated_at
        self.estimated_at = len(X) if estimate else self.estimated_at
        xl, xu = self.problem.xl, self.problem.xu
        self.model = SurrogateModel(xl, xu, n_restarts=sur["restarts"], random_state=opt["seed"] + 1000 * iteration).fit(
            X, Y, noise_var=var, trend=T, warm_start=self.model if warm and estimate else None,
            frozen=None if estimate else self.model)
        if self.quantities:  # one GP per constrained quantity, on the same simulated designs
            self.constraint_model = SurrogateModel(xl, xu, n_restarts=sur["restarts"],
                                                   random_state=opt["seed"] + 1000 * iteration + 500,
                                                   names=tuple(self.quantities)).fit(
                X, np.array([[r.rms["constraints"][q] for q in self.quantities] for r in self.evaluated]),
                warm_start=self.constraint_model if warm and estimate else None,
                frozen=None if estimate else self.constraint_model)
        self.counter.timing["gp_fit"] += time.perf_counter() - t0

    def predicted_violations(self, constraint_model, Xc: np.ndarray) -> np.ndarray:
        """pymoo's G of the constraint GPs' mean predictions (n, k)."""
        mean = constraint_model.predict(Xc)[0]
        return np.stack([c.violation(mean[:, j]) for j, c in enumerate(self.study.constraints)], axis=-1)

    def screen(self, iteration: int, start: np.ndarray, variation: PaperVariation) -> tuple[np.ndarray, np.ndarray]:
        """NSGA-II on the GPs from ``start`` (the simulated front, topped up with random designs): the
        candidates and their lower confidence bounds."""
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.operators.mutation.nom import NoMutation
        from pymoo.operators.sampling.rnd import FloatRandomSampling
        from pymoo.optimize import minimize
        opt, sur = self.study.optimizer, self.study.surrogate
        t_screen, trend_before = time.perf_counter(), self.counter.timing["trend"]
        start = start[: sur["candidates"]]
        if len(start) < sur["candidates"]:  # fill the screening population with random designs
            fill = FloatRandomSampling()(self.problem, sur["candidates"] - len(start),
                                         random_state=np.random.default_rng(opt["seed"] + iteration)).get("X")
            start = np.vstack([start, fill])
        res = minimize(ScreeningProblem(self, self.model, self.constraint_model),
                       NSGA2(pop_size=sur["candidates"], sampling=start, crossover=variation, mutation=NoMutation(),
                             eliminate_duplicates=True),
                       ("n_gen", sur["screening_generations"]), seed=opt["seed"] + iteration, verbose=False)
        self.counter.timing["screening"] += (time.perf_counter() - t_screen
                                             - (self.counter.timing["trend"] - trend_before))
        return res.pop.get("X"), res.pop.get("F")

    def picks(self, cand: np.ndarray, pred: np.ndarray, front_Y: np.ndarray, known: np.ndarray, n: int,
              ideal: np.ndarray, nadir: np.ndarray) -> list[int]:
        """The ``n`` candidates to simulate: the largest greedy hypervolume contributions; with constraints
        those predicted feasible first, then the least predicted violation."""
        from surrogates.screening import select_infill
        if not self.quantities:
            return select_infill(cand, pred, front_Y, n, ideal=ideal, nadir=nadir, known=known)
        G = np.maximum(self.predicted_violations(self.constraint_model, cand), 0.0).sum(axis=1)
        ok = np.flatnonzero(G <= 0.0)
        picks = [int(ok[i]) for i in select_infill(cand[ok], pred[ok], front_Y, n, ideal=ideal, nadir=nadir,
                                                   known=known)]
        return picks + [int(i) for i in np.argsort(G, kind="stable") if G[i] > 0.0][: n - len(picks)]


def surrogate_loop(study: Study, evaluate_opt: "ArchivedEvaluator", archive: Archive, ideal: np.ndarray,
                   nadir: np.ndarray, counter: EvaluationCounter, *, progress: bool,
                   decide: "Callable[[FirstRound], bool] | None" = None):
    """Surrogate-assisted NSGA-II (see :mod:`surrogates.screening`).

    The initial population is the one plain NSGA-II would start from (same sampling, same seed).
    Then, until the budget of simulated designs is spent: fit one GP per objective to every
    simulated design (with the frequency-domain estimate as trend, by default); run NSGA-II on
    the GPs' lower confidence bounds, seeded with the simulated front, so that many more
    candidates are screened than simulated; simulate the ``infill`` candidates with the largest
    greedy hypervolume contribution; archive them.

    ``decide`` (``surrogate.enabled = 'auto'``): after the first round's screening, before its picks are
    simulated, it gets what that round cost (:class:`workbench.switch.FirstRound`); if it returns False
    the loop stops and returns None (plain NSGA-II then starts from the same, archived, population).
    """
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from tqdm.auto import tqdm  # a widget in a notebook, a text bar in a terminal

    opt, sur = study.optimizer, study.surrogate
    problem = SuspensionProblem(study.space)
    X0 = FloatRandomSampling()(problem, opt["population"], random_state=np.random.default_rng(opt["seed"])).get("X")
    state = _LoopState(study, evaluate_opt, counter, problem, surrogate_trend(study),
                       [c.quantity for c in study.constraints])
    variation = PaperVariation(crossover_probability=opt["crossover_probability"], ratio=opt["crossover_ratio"],
                               scale=opt["mutation_scale"], shrink=opt["mutation_shrink"],
                               generations=sur["screening_generations"])
    history: list[tuple[int, float, int]] = []
    state.simulate(X0, 0)
    iteration = 0
    bar = tqdm(total=sur["budget"], initial=len(state.evaluated), desc=f"{study.name} (surrogate)", unit="sim",
               disable=not progress, file=sys.stderr)
    try:
        while True:
            X, Y, var = _training_set(state.evaluated)
            keep = _simulated_front(study, state.evaluated, Y)
            hv = hypervolume(Y[keep], ideal, nadir)
            history.append((iteration, hv, len(keep)))
            archive.record_generation(iteration, hv, len(keep))
            bar.set_postfix(hv=f"{hv:.4f}", front=len(keep))
            if len(state.evaluated) >= sur["budget"]:
                break
            iteration += 1
            T = state.trend(X, keep=True)
            state.fit(iteration, X, Y, var, T)
            cand, pred = state.screen(iteration, X[keep], variation)
            picks = state.picks(cand, pred, Y[keep], X, min(sur["infill"], sur["budget"] - len(state.evaluated)),
                                ideal, nadir)
            if not picks:
                break
            if decide is not None:  # 'auto': measure this first round, then continue or hand over to plain
                if not decide(_first_round(problem, state.evaluated, X, Y, var, T, state.model, counter)):
                    return None
                decide = None
            bar.update(len(state.simulate(cand[picks], iteration)))
    finally:
        bar.close()
    X, Y, _ = _training_set(state.evaluated)
    keep = _simulated_front(study, state.evaluated, Y)
    if state.model is not None:
        counter.diagnostics = {k: v.to_dict() for k, v in state.model.diagnostics(warn=True).items()}
    if state.constraint_model is not None:
        counter.diagnostics.update({k: v.to_dict() for k, v in state.constraint_model.diagnostics(warn=True).items()})
    stop = f"spent the budget of {sur['budget']} simulated designs in {iteration} surrogate iterations"
    return X[keep], Y[keep], history, iteration, stop, state.model


def _first_round(problem, evaluated: list[Record], X, Y, var, T, model, counter: EvaluationCounter) -> FirstRound:
    """What the first screening round cost, for the auto switch; the conditioning time is measured here,
    by one refit of the same designs with the round's hyper-parameters kept."""
    from surrogates.gp import SurrogateModel
    t0 = time.perf_counter()
    SurrogateModel(problem.xl, problem.xu, n_restarts=0).fit(X, Y, noise_var=var, trend=T, frozen=model)
    conditioning = time.perf_counter() - t0
    return FirstRound(seconds_per_design=float(np.mean([r.wall_time for r in evaluated])), initial=len(evaluated),
                      gp_fit=counter.timing["gp_fit"], conditioning=conditioning,
                      screening=counter.timing["screening"],
                      trend_per_design=counter.timing["trend"] / max(1, counter.trend_frequency),
                      trended=counter.trend_frequency)


def _simulated_front(study: Study, records: list[Record], Y: np.ndarray) -> np.ndarray:
    """Indices of the simulated front: the non-dominated feasible designs (with constraints: pymoo's
    constrained domination on the simulated values; if none is feasible, the least infeasible one)."""
    if not study.constraints:
        return non_dominated(Y)
    violation = np.maximum(constraint_violations(study, records), 0.0).sum(axis=1)
    feasible = np.flatnonzero(violation <= 0.0)
    if feasible.size == 0:
        return np.array([int(np.argmin(violation))])
    return feasible[non_dominated(Y[feasible])]


def _training_set(records: list[Record]):
    """The GP training set of archived records (:func:`surrogates.screening.training_set`)."""
    from surrogates.screening import training_set
    if not records:
        return training_set(np.empty((0, 6)), np.empty((0, 3)))
    time_stats = all(r.variances is not None and r.realizations for r in records)
    return training_set(np.stack([r.design for r in records]), np.stack([r.objectives for r in records]),
                        np.stack([r.variances for r in records]) if time_stats else None,
                        np.array([r.realizations for r in records]) if time_stats else None)
