"""Run a design study: NSGA-II over the six design variables, archived, resumable.

:func:`run_study` returns a :class:`StudyResult` holding everything the report, the figures and
the notebooks show; it writes nothing but its archive (``workbench.output`` writes the output
folder). It drives pymoo's NSGA-II by ask/tell. Every candidate is first looked up in
the study archive; only missing designs are evaluated (in one batch per generation) and stored
in one transaction. With the same study file and seed, a re-run, after a completed or an
interrupted run, evaluates nothing twice and arrives at the same front.

Stopping: after ``optimizer.generations``, or earlier when the normalised hypervolume of the
current front has improved by less than ``optimizer.tolerance`` (relative) over the last
``optimizer.stall_generations`` generations (a decrease counts as no improvement). The paper's
MATLAB tool measures stall on the spread of the front; the hypervolume is used here because it
is measured against a fixed reference box, so a front that merely spreads, or shifts its
crowding-truncated points, does not count as progress. (It is not monotone: NSGA-II keeps at
most one population of front points, and crowding truncation can drop volume.)

The study driver's parts: :mod:`workbench.studyeval` (a batch of designs at the study's fidelity,
through the archive), :mod:`workbench.screened` (the GP-screened loop), :mod:`workbench.interest`
(the designs of interest and the verified front).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from workbench.archive import Archive, ArchiveError, Record, move_aside, stored_signature
from workbench.indicators import hypervolume, non_dominated
from workbench.nsga import PaperVariation, SuspensionProblem
from workbench.objectives import OBJECTIVE_UNITS, OBJECTIVES
from workbench.study import Study
from workbench.timedomain import TimeResponse
from workbench.vehicle import CORNERS
from workbench.errors import InputError
from workbench.interest import (
    analyse_designs_of_interest, designs_of_interest, verify_front, warn_at_rest, warn_outside_box,
)
from workbench.screened import surrogate_choice, surrogate_loop
from workbench.studyeval import (
    ArchivedEvaluator, EvaluationCounter, constraint_violations, make_evaluator, normalisation,
)


@dataclass(frozen=True)
class StudyResult:
    """Everything a finished (or resumed) study found, for the report, the figures and notebooks.

    Attributes
    ----------
    study : Study
    out : Path, or None for a study run in memory (``run_study(archive=None)``); the output folder (it holds the archive)
    front_X, front_F : ndarray, shape (n, 6) and (n, 3); the final front, at the search fidelity
    reference_F : ndarray, shape (3,); x_R at the search fidelity
    interest : dict
        name -> {"design", "objectives" (means at the designs-of-interest fidelity), "variance",
        "rms", "front_index", "front_objectives"}
    interest_note : str or None
    hypervolume : dict; value, box and its definition
    history : list of (generation, hypervolume, front size)
    counter : EvaluationCounter
    generations_run : int
    stop_reason : str
    archive_records : list of Record; every archived evaluation
    natural_frequencies : dict; name -> ndarray (8,), Hz, of x_R and x_TP
    ride_figures : dict; name -> the flat-ride figures, ride bands and contact probability of x_R and
        x_TP (:func:`workbench.ridesummary.ride_figures`; the first condition's road with conditions)
    time_histories : TimeResponse or None
        x_R and x_TP (in ``time_history_names`` order) on realization 0 of the designs-of-interest
        seed, first :data:`HISTORY_WINDOW` seconds.
    time_history_names : tuple of str
    archive_front_X, archive_front_F : ndarray
        The non-dominated set of every design the search evaluated (the archive at the search
        fidelity); ``front_X, front_F`` are the final population's non-dominated designs (the paper's
        semantics, which crowding truncation can leave smaller). ``hypervolume`` holds both values.
    paper_change_percent : dict; the paper's x_TP against x_R (Table 9), for comparison
    surrogate_json : str or None; the last surrogate model (``surrogate.json``)
    surrogate_decision : dict or None
        With ``surrogate.enabled = 'auto'``: the choice, what was measured and both predicted wall times.
    verified_F, verified_feasible : ndarray or None
        The verified front: each front design's objectives re-evaluated at the designs-of-interest
        fidelity on seeds the search never used (:func:`verification_seed`), and with constraints
        whether it meets them there; ``hypervolume["verified"]`` is their hypervolume.
    front_conditions : list or None
        With ``[[condition]]``: each front design's list of per-condition figures (name, seed,
        objectives, variances, constraints, contacts), as archived.
    front_constraints, front_feasible : ndarray or None
        With ``[constraints]``: each front design's constrained quantities (the study's order)
        and whether it meets them all. The front is the feasible one when any design is feasible
        (pymoo's constrained domination), else the least infeasible designs.
    """

    study: Study
    out: Path | None
    front_X: np.ndarray
    front_F: np.ndarray
    reference_F: np.ndarray
    interest: dict
    interest_note: str | None
    hypervolume: dict
    history: list[tuple[int, float, int]]
    counter: EvaluationCounter
    generations_run: int
    stop_reason: str
    archive_records: list[Record] = field(default_factory=list)
    natural_frequencies: dict = field(default_factory=dict)
    ride_figures: dict = field(default_factory=dict)  # x_R and x_TP: workbench.ridesummary.ride_figures
    time_histories: TimeResponse | None = None
    time_history_names: tuple[str, ...] = ()
    paper_change_percent: dict = field(default_factory=dict)
    surrogate_json: str | None = None
    archive_front_X: np.ndarray | None = None
    archive_front_F: np.ndarray | None = None
    front_constraints: np.ndarray | None = None  # (n, k): each front design's constraint quantities (study order)
    front_feasible: np.ndarray | None = None  # (n,) bool: every constraint met
    front_conditions: list | None = None  # with conditions: each front design's per-condition figures (its record's)
    surrogate_decision: dict | None = None  # surrogate.enabled = 'auto': the switch's choice (workbench.switch)
    verified_F: np.ndarray | None = None  # (n, 3): the front at the designs-of-interest fidelity, unseen seeds
    verified_feasible: np.ndarray | None = None  # (n,) with constraints: feasible at that fidelity

    def to_dict(self) -> dict:
        """What ``summary.json`` holds: the study, the front (search and verified objectives, feasibility,
        conditions), the archive's front, the designs of interest, the hypervolumes, the evaluations'
        counts, the settings and the units."""
        return _summary(self)

    def to_frame(self):
        """The front as a pandas DataFrame, a row per front design (index ``front``): the design
        variables, the search objectives F1-F3, the verified ones (``F1_verified``...), the designs
        of interest by name (``interest``) and, with constraints, ``feasible``."""
        import pandas as pd
        columns = {n: self.front_X[:, j] for j, n in enumerate(self.study.space.names)}
        columns |= {n: self.front_F[:, j] for j, n in enumerate(OBJECTIVES)}
        if self.verified_F is not None:
            columns |= {f"{n}_verified": self.verified_F[:, j] for j, n in enumerate(OBJECTIVES)}
        columns["interest"] = [", ".join(n for n, i in self.interest.items() if i.get("front_index") == row)
                               for row in range(len(self.front_F))]  # x_T1 and x_TP may be one design
        if self.front_feasible is not None:
            columns["feasible"] = self.front_feasible
        frame = pd.DataFrame(columns, index=pd.RangeIndex(len(self.front_F), name="front"))
        frame.attrs["caption"] = self.caption()
        return frame

    def caption(self) -> str:
        hv = self.hypervolume
        return (f"Study {self.study.name}: {len(self.front_F)} front designs after {self.generations_run} generations "
                f"({self.stop_reason}); hypervolume {hv['value']:.4g}, verified {hv.get('verified', float('nan')):.4g}; "
                + ("in memory" if self.out is None else f"folder {self.out}"))

    def plot(self, ax=None):
        """The 3-D front with the designs of interest on ``ax``, a 3-D axes
        (:func:`workbench.plotting.study_front_plot`); returns the axes."""
        from workbench import plotting
        return plotting.study_front_plot(self, ax=ax)

    def _repr_html_(self) -> str:
        return f"<p>{self.caption()}</p>" + self.to_frame().to_html(float_format=lambda v: f"{v:.5g}")


def prepare_output(study: Study, out: Path, *, force: bool) -> Path | None:
    """Create the output folder; with ``force`` move an existing one of another configuration aside (nothing
    is deleted; a folder of the same study is resumed, and one that another process holds is refused)."""
    moved = None
    same = force and out.is_dir() and stored_signature(out / "archive.sqlite") == study.signature()
    if force and out.exists() and not same:
        moved = move_aside(out)
    elif out.exists() and not out.is_dir():
        raise ArchiveError("--out", str(out), "a folder (this path is a file)")
    elif out.exists() and any(out.iterdir()) and not (out / "archive.sqlite").exists():
        raise ArchiveError("--out", str(out), "an empty folder or a study folder with an archive.sqlite; this one "
                           "holds other files, which would be overwritten (use --force to move it aside)")
    out.mkdir(parents=True, exist_ok=True)
    return moved


def _nsga_loop(study: Study, evaluate_opt: "ArchivedEvaluator", archive: Archive, ideal: np.ndarray,
               nadir: np.ndarray, counter: EvaluationCounter, *, progress: bool, extend_to: int | None = None):
    """Plain NSGA-II by ask/tell: every offspring is simulated (or found in the archive). ``extend_to``:
    run that many generations, the stall test off (the mutation schedule stays the file's)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator as PymooEvaluator
    from pymoo.operators.mutation.nom import NoMutation
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.problems.static import StaticProblem
    from tqdm.auto import tqdm  # a widget in a notebook, a text bar in a terminal

    opt = study.optimizer
    problem = SuspensionProblem(study.space, n_constraints=len(study.constraints))
    algorithm = NSGA2(pop_size=opt["population"], sampling=FloatRandomSampling(),
                      crossover=PaperVariation(crossover_probability=opt["crossover_probability"],
                                               ratio=opt["crossover_ratio"], scale=opt["mutation_scale"],
                                               shrink=opt["mutation_shrink"], generations=opt["generations"]),
                      mutation=NoMutation(), eliminate_duplicates=True)
    total = opt["generations"] if extend_to is None else extend_to
    algorithm.setup(problem, termination=("n_gen", total), seed=opt["seed"], verbose=False)
    history: list[tuple[int, float, int]] = []
    stop_reason = f"completed {total} generations" + ("" if extend_to is None else
                                                      f" (extended from the study's {opt['generations']})")
    bar = tqdm(total=total, desc=f"{study.name}", unit="gen", disable=not progress, file=sys.stderr)
    generation = 0
    first_feasible = None  # the first generation whose population holds a feasible design
    try:
        while algorithm.has_next():
            pop = algorithm.ask()
            generation += 1
            records = evaluate_opt(pop.get("X"), generation=generation, purpose="optimisation")
            F = np.stack([r.objectives for r in records])
            G = constraint_violations(study, records)  # pymoo's constrained domination: feasible first
            PymooEvaluator().eval(StaticProblem(problem, F=F, **({} if G is None else {"G": G})), pop)
            algorithm.tell(infills=pop)
            front_F = algorithm.opt.get("F")
            hv = hypervolume(front_F, ideal, nadir)
            history.append((generation, hv, len(front_F)))
            archive.record_generation(generation, hv, len(front_F))
            bar.set_postfix(population_hv=f"{hv:.4f}", front=len(front_F))  # the final population's front
            bar.update(1)
            stall = opt["stall_generations"]
            # With constraints the stall test starts once the population holds a feasible design: before,
            # the front is the least infeasible point, whose volume says nothing of the falling violation.
            if first_feasible is None and (G is None or bool(np.any(algorithm.opt.get("CV") <= 0.0))):
                first_feasible = generation
            if extend_to is None and first_feasible is not None and generation - first_feasible >= stall:
                old = history[-1 - stall][1]
                if hv - old <= opt["tolerance"] * max(hv, 1e-300):
                    stop_reason = (f"stalled: hypervolume improved by less than {opt['tolerance']:g} (relative) "
                                   f"over {stall} generations")
                    _finish(bar, f"{study.name} (stalled at generation {generation})")
                    break
    finally:
        bar.close()
    opt_pop = algorithm.opt  # with constraints: the feasible front, or the least infeasible if none is feasible
    return opt_pop.get("X"), opt_pop.get("F"), history, generation, stop_reason


def _obj(values) -> dict:
    return {n: float(v) for n, v in zip(OBJECTIVES, values)}


def _flags(entry: dict) -> dict:
    """A design of interest's engineering flags for summary.json: its static sag by corner (mm) and the variables
    on a bound of the box (an archive resumed from before they were kept has neither)."""
    if "static_sag" not in entry:
        return {}
    return {"static_sag_mm": {c: 1e3 * float(s) for c, s in zip(CORNERS, entry["static_sag"])},
            "at_bounds": dict(entry["at_bounds"])}


def _summary(result) -> dict:
    """The JSON of a StudyResult (summary.json)."""
    study = result.study
    records = result.archive_records
    time_realizations = sum((r.realizations or 0) for r in records if r.method == "time") * len(study.roads)
    frequency = sum(1 for r in records if r.method == "frequency")
    interest = {n: {"design": v["design"], "objectives": _obj(v["objectives"]),
                    "variance": None if v["variance"] is None else _obj(v["variance"]),
                    "front_objectives": _obj(v["front_objectives"]), **_flags(v),
                    **({"conditions": _conditions_json(v["rms"]["conditions"])} if "conditions" in v["rms"] else {})}
                for n, v in result.interest.items() if n != "x_R"}
    ref = result.interest["x_R"]
    changes = {}
    if "x_TP" in result.interest:
        tp = result.interest["x_TP"]["objectives"]
        changes = {n: 100.0 * (float(tp[j]) - float(ref["objectives"][j])) / float(ref["objectives"][j])
                   for j, n in enumerate(OBJECTIVES)}
    return {
        "study": study.name,
        "description": study.description,
        "signature": study.signature(),  # of every setting the numbers depend on: kept results know their study
        "reference": {"design": ref["design"], "objectives": _obj(ref["objectives"]),
                      "variance": None if ref["variance"] is None else _obj(ref["variance"]),
                      **({"conditions": _conditions_json(ref["rms"]["conditions"])} if "conditions" in ref["rms"]
                         else {}),
                      "front_fidelity_objectives": _obj(result.reference_F), **_flags(ref)},
        "front": [{"design": study.space.to_dict(x), "objectives": _obj(f),
                   **({} if result.verified_F is None else {"verified_objectives": _obj(result.verified_F[i])}),
                   **({} if result.front_feasible is None else
                      {"feasible": bool(result.front_feasible[i]),
                       "constraints": dict(zip([c.quantity for c in study.constraints],
                                               map(float, result.front_constraints[i])))}),
                   **({} if result.front_conditions is None else
                      {"conditions": _conditions_json(result.front_conditions[i])})}
                  for i, (x, f) in enumerate(zip(result.front_X, result.front_F))],
        "constraints": [c.text() for c in study.constraints],
        **study.conventions.to_dict(),
        **({} if study.mission is None else {"conditions": study.mission.to_dict()}),
        "archive_front": [{"design": study.space.to_dict(x), "objectives": _obj(f)}
                          for x, f in zip(result.archive_front_X, result.archive_front_F)],
        "designs_of_interest": interest,
        "ride_figures": result.ride_figures,
        "designs_of_interest_note": result.interest_note,
        "x_TP_change_percent": changes,
        "paper_x_TP_change_percent": dict(result.paper_change_percent),
        "hypervolume": result.hypervolume,
        "hypervolume_history": [{"generation": g, "value": hv, "front_size": n} for g, hv, n in result.history],
        "evaluations": {"time_realizations": time_realizations, "frequency": frequency + result.counter.trend_frequency,
                        "surrogate": result.counter.surrogate_predictions,
                        "optimisation_designs": sum(1 for r in records if r.purpose == "optimisation"),
                        "archive_records": len(records),
                        "computed_this_run": {"time_realizations": result.counter.computed_time_realizations,
                                              "frequency": result.counter.computed_frequency,
                                              "from_archive": result.counter.from_archive}},
        "seed": study.optimizer["seed"],
        "fidelity": study.fidelity,
        "optimizer": study.optimizer,
        "generations_run": result.generations_run,
        "stop_reason": result.stop_reason,
        "designs_of_interest_settings": study.designs_of_interest,
        "surrogate": {**study.surrogate, "diagnostics": result.counter.diagnostics,
                      **({"timing_s": dict(result.counter.timing)} if study.surrogate_mode != "off" else {}),
                      **({"decision": result.surrogate_decision} if result.surrogate_decision else {})},
        "units": {**OBJECTIVE_UNITS, "design": dict(zip(study.space.names, study.space.units))},
        **({"controller": study.settings["controller"]} if "controller" in study.settings else {}),
    }


def _conditions_json(conditions: list[dict]) -> list[dict]:
    """A record's per-condition figures for ``summary.json``: objectives by name."""
    return [{"name": c["name"], "seed": c["seed"], "objectives": _obj(c["objectives"]),
             "variance": None if c.get("variances") is None else _obj(c["variances"]),
             **{k: c[k] for k in ("constraints", "contacts") if k in c}} for c in conditions]


def run_study(study: Study, *, out: str | Path | None = None, force: bool = False,
              progress: bool = True, log: Callable[[str], None] | None = None,
              pool=None, generations: int | None = None, archive: bool | None = True) -> StudyResult:
    """Run (or resume) a study; return its :class:`StudyResult`. See the module docstring.

    It writes its archive, ``archive.sqlite`` in the output folder, and nothing else. ``archive``
    None (or False): the study runs in memory, with the same numbers, and writes nothing; it cannot
    resume, and its result has no folder (``out`` None; ``workbench.output.write_study`` refuses it).
    ``pool``: a :mod:`workbench.parallel` executor for the population evaluations (default serial).
    ``generations``: extend the study to this many generations in all, more than its file's: NSGA-II
    replays the file's generations from the archive (the same seed, the same mutation schedule, so
    nothing is recomputed) and goes on, without the stall test (plain NSGA-II only).
    """
    _check_run(study, out, force, generations, archive)
    log = log or (lambda msg: print(f"workbench: {msg}", file=sys.stderr))
    out_dir = Path(out or study.output or Path("out") / study.name) if archive else None
    moved = prepare_output(study, out_dir, force=force) if archive else None
    if moved is not None:
        log(f"moved the previous study folder aside to {moved}")
    counter = EvaluationCounter()
    path = out_dir / "archive.sqlite" if archive else None
    with Archive(path, signature=study.signature(), study_name=study.name) as archive:
        if archive.count() > 0:
            log(f"resuming from {archive.count()} archived evaluations in {path}")
        evaluate_opt = ArchivedEvaluator(archive, study.fidelity_key(), study.fidelity,
                                         make_evaluator(study, pool=pool), counter, len(study.roads))
        ideal, nadir = normalisation(study)
        warn_at_rest(study, ["x_R"], study.reference_vector, sag=True)
        reference_F = evaluate_opt(study.reference_vector, generation=None, purpose="reference")[0].objectives
        warn_outside_box(reference_F, nadir)
        furthest = max(archive.generations(), default=None)  # (generation, hypervolume, front size)
        (front_X, front_F, history, generation, stop_reason, model), decision = _search(
            study, evaluate_opt, archive, ideal, nadir, counter, progress=progress, generations=generations, log=log)
        _refuse_going_back(furthest, generation, model, out_dir)
        interest, note, doi_fidelity, doi_key = designs_of_interest(study, archive, evaluate_opt, front_X, front_F,
                                                                    reference_F, counter, pool=pool, log=log)
        verified, verified_hv = verify_front(study, archive, front_X, counter, doi_fidelity, doi_key, ideal, nadir,
                                             pool=pool, log=log)
        records = archive.records()  # with the verification's records
    archived, archive_hv = _archive_front(study, records, front_X, ideal, nadir)
    hv = {"value": hypervolume(front_F, ideal, nadir), "reference_point": nadir.tolist(), "ideal": ideal.tolist(),
          "nadir": nadir.tolist(), "normalisation": NORMALISATION}
    # built once, from what the search, the designs of interest, the verification and the archive returned
    return StudyResult(study, out_dir, front_X, front_F, reference_F, interest, note, {**hv, **verified_hv, **archive_hv},
                       history, counter, generation, stop_reason, records,
                       surrogate_json=None if model is None else model.to_json(), surrogate_decision=decision,
                       **verified, **archived, **analyse_designs_of_interest(study, interest))


def _refuse_going_back(furthest, generation: int, model, out_dir) -> None:
    """A plain NSGA-II run that ends before the archive's furthest generation (a study extended with
    ``--generations``, then run again without it or with fewer) would write an older front over the
    extended one: refused, naming the option that reports it. It has computed nothing: it replayed the
    archive. (A screened study cannot be extended.)"""
    if furthest is None or model is not None or generation >= furthest[0]:
        return
    last, hv, _ = furthest
    raise InputError("--generations", f"(this run: {generation})",
                     f"--generations {last} or more: {out_dir} holds a study run to generation {last} (hypervolume "
                     f"{hv:.5f}), whose outputs a run ending at generation {generation} would replace with an older "
                     "front; or another --out for this one")


def _finish(bar, description: str) -> None:
    """A progress bar that stops short of its total on purpose ends complete, saying why: a bar left at 26/30
    reads as a failure (tqdm's notebook widget turns it red)."""
    bar.total = bar.n
    if hasattr(bar, "container"):  # tqdm.notebook's widget keeps its own maximum
        bar.container.children[1].max = bar.n
    bar.set_description(description)


def _check_run(study: Study, out, force: bool, generations: int | None, archive) -> None:
    """Refuse the arguments of :func:`run_study` that cannot go together, naming them."""
    if generations is not None:
        if study.surrogate_mode != "off":
            raise InputError("--generations", generations, "no value for a surrogate study or surrogate.enabled = "
                             "'auto' (a screened study runs to its budget)")
        if generations <= study.optimizer["generations"]:
            raise InputError("--generations", generations, f"more than the study's optimizer.generations = "
                             f"{study.optimizer['generations']} (it extends a study)")
    if archive not in (True, False, None):
        raise InputError("archive", archive, "True (the study folder's archive.sqlite) or None (in memory)")
    if not archive and (out is not None or force):
        raise InputError("out" if out is not None else "force", out if out is not None else force,
                         "no value with archive=None: a study in memory has no folder")


#: How the hypervolume box is built (:func:`workbench.studyeval.normalisation`), in ``summary.json``.
NORMALISATION = ("(F - ideal) / (nadir - ideal); reference point (1, 1, 1); nadir = nadir_factor x frequency-domain "
                 "F(x_R) (a nonlinear car's equivalent-linear estimate)")


def _search(study: Study, evaluate_opt: ArchivedEvaluator, archive: Archive, ideal, nadir, counter, *,
            progress: bool, generations: int | None, log):
    """The search: the screened loop where the study asks for it (or the auto switch chooses it), else
    plain NSGA-II. ``((front_X, front_F, history, generation, stop_reason, model), decision)``."""
    searched = None
    screened, decide, decision = surrogate_choice(study, archive, log)
    if screened:
        searched = surrogate_loop(study, evaluate_opt, archive, ideal, nadir, counter, progress=progress,
                                  decide=decide)
        decision = decision or getattr(decide, "decision", None)
    if searched is None:
        searched = (*_nsga_loop(study, evaluate_opt, archive, ideal, nadir, counter, progress=progress,
                                extend_to=generations), None)
    return searched, decision


def _archive_front(study: Study, records: list[Record], front_X: np.ndarray, ideal, nadir) -> tuple[dict, dict]:
    """The non-dominated (feasible) designs among every design the search evaluated, with each front
    design's objectives at each condition and its constraints' quantities: ``(fields, hypervolume)``, the
    :class:`StudyResult` fields and the hypervolume's ``archive_value``."""
    searched = [r for r in records if r.purpose == "optimisation"]
    fields: dict = {}
    if study.mission is not None:  # each front design's objectives, constraints and contacts at each condition
        by_design = {r.design.tobytes(): r for r in searched}
        fields["front_conditions"] = [by_design[np.asarray(x, dtype=float).tobytes()].rms["conditions"]
                                      for x in front_X]
    if study.constraints:  # the archive's front among the feasible designs, if any is feasible
        G = constraint_violations(study, searched)
        feasible = np.all(G <= 0.0, axis=1)
        by_design = {r.design.tobytes(): r for r in searched}
        if feasible.any():
            searched = [r for r, ok in zip(searched, feasible) if ok]
        front_records = [by_design[np.asarray(x, dtype=float).tobytes()] for x in front_X]
        fields["front_constraints"] = np.array([[r.rms["constraints"][c.quantity] for c in study.constraints]
                                                for r in front_records])
        fields["front_feasible"] = np.all(constraint_violations(study, front_records) <= 0.0, axis=1)
    F_all = np.stack([r.objectives for r in searched])
    keep = non_dominated(F_all)
    fields["archive_front_X"] = np.stack([searched[i].design for i in keep])
    fields["archive_front_F"] = F_all[keep]
    return fields, {"archive_value": hypervolume(fields["archive_front_F"], ideal, nadir)}
