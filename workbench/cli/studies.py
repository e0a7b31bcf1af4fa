"""The study commands, each its parser and its body: ``optimize``, ``sensitivity``, ``refine``,
``archive``, ``report`` and ``reference``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from workbench.cli.interrupt import _interrupted
from workbench.cli.options import (
    _add_conventions_options, _add_dask_options, _add_statistics_options, _add_yes_option, _conventions, _duration,
    _long_work, _pool, _time_fidelity,
)
from workbench.cli.render import _WARNINGS, _print_study, emit_json, refined_cells
from workbench.defaults import SEED
from workbench.errors import InputError, require_int


def add_parsers(sub) -> None:
    """The studies' commands: optimize, sensitivity, refine, archive, report, reference."""
    p = sub.add_parser("optimize", help="run or resume an NSGA-II design study from a study file")
    p.add_argument("study", metavar="STUDY.toml", help="study file (data only), e.g. studies/paper.toml")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the study's [study] output)")
    p.add_argument("--force", action="store_true",
                   help="move an existing output folder of a different configuration aside and start over (a "
                        "folder of the same study resumes; one another process is using is refused)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures and report.html")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    _add_dask_options(p, "evaluate populations on a dask.distributed cluster (same front as serial): ")
    p.add_argument("--generations", default=None, metavar="N",
                   help="extend a study to N generations in all (more than its file's): the search replays from "
                        "its archive, recomputing nothing, and goes on; the stall test is off")
    p.add_argument("--surrogate", choices=("auto", "on", "off"), default=None,
                   help="override surrogate.enabled: on (GP screening), off (plain NSGA-II) or auto (measure the "
                        "first population and screening round, predict both wall times, run the faster)")
    _add_yes_option(p)
    p.add_argument("--json", action="store_true", help="print summary.json on stdout")

    p = sub.add_parser("sensitivity", help="Sobol first-order and total indices of a study's objectives and "
                                           "constraints over its design space and conditions (SALib)")
    p.add_argument("study", metavar="STUDY.toml", help="study file (data only), e.g. studies/paper.toml")
    p.add_argument("--samples", default="512", metavar="N",
                   help="SALib's base sample, a power of 2 (default 512): N (k + 2) evaluations for k variables")
    p.add_argument("--method", choices=("frequency", "time", "surrogate"), default="frequency",
                   help="frequency: the noise-free estimate (default); time: the study's time-domain fidelity; "
                        "surrogate: the GP a screened study saved (--surrogate)")
    p.add_argument("--surrogate", default=None, metavar="FILE.json",
                   help="with --method surrogate: the surrogate.json in a screened study's output folder")
    p.add_argument("--seed", default=str(SEED), metavar="SEED", help=f"seed of the sample and of the bootstrap (default {SEED})")
    p.add_argument("--plot", default=None, metavar="DIR", help="write the bar chart sensitivity.png into DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    _add_yes_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("refine", help="refine front points of a finished study by Ipopt (epsilon constraints)")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--points", default="5", metavar="N", help="front points to refine, spread along the front")
    p.add_argument("--minimise", choices=("F1", "F2", "F3"), default="F1",
                   help="objective to minimise; the other two are constrained to their start values (default F1)")
    p.add_argument("--realizations", default=None, metavar="R",
                   help="time-domain realizations of the paired check (default: the study's designs_of_interest)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("archive", help="check a study's archive, or salvage the intact records of a damaged one")
    p.add_argument("action", choices=("check", "salvage"),
                   help="check: SQLite's integrity check and every record's checksum; salvage: copy every intact "
                        "record into a fresh archive and move the damaged file aside")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("report", help="a finished study's report: report.md on stdout, or --html, one "
                                      "self-contained page with the interactive 3-D front")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--html", action="store_true", help="write STUDY_OUT_DIR/report.html (works offline)")
    p.add_argument("--json", action="store_true", help="print the study's summary.json (validated) as one JSON object")

    p = sub.add_parser("reference", help="reproduce the paper's Tables 8-11 beside the workbench's values")
    _add_statistics_options(p)
    _add_conventions_options(p, stroke=False)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _seconds_per_design(study, fidelity: dict) -> float:
    """About how long one design of ``study`` takes at ``fidelity`` (serially, every road), by the measured rates."""
    from workbench.evaluation import estimate_seconds
    from workbench.studyeval import time_engine
    if fidelity["method"] == "time":
        return estimate_seconds(time_engine(study), 1, fidelity["realizations"]) * len(study.roads)
    per = 3.1e-3 if not study.vehicle.is_linear else 1.2e-3  # the equivalent linearization, or the linear car
    return per * len(study.roads)


def _study_estimate(study, generations: int | None = None) -> tuple[float, str]:
    """At most how many designs a study evaluates (to ``generations``, default its file's), and about how long
    that takes (serially): (seconds, text)."""
    opt = study.optimizer
    designs = (study.surrogate["budget"] if study.surrogate_mode == "on" else
               opt["population"] * (generations or opt["generations"]))
    seconds = _seconds_per_design(study, study.fidelity) * designs
    mode = study.surrogate_mode
    note = ("plus the Gaussian-process screening, about 2 s per iteration" if mode == "on" else
            "the stall criterion may stop it sooner" if mode == "off" else
            f"plain NSGA-II; {study.surrogate['budget']} with GP screening, which surrogate.enabled = 'auto' "
            "chooses if it predicts it faster")
    return seconds, f"at most {designs} designs to evaluate, about {_duration(seconds)} of simulation ({note})"


def cmd_optimize(args) -> int:
    from workbench.optimize import run_study
    from workbench.output import write_study
    from workbench.study import load_study
    study = load_study(args.study, surrogate=args.surrogate)
    out = Path(args.out) if args.out is not None else Path(study.output or Path("out") / study.name)
    generations = None if args.generations is None else require_int("--generations", args.generations, 1)
    seconds, estimate = _study_estimate(study, generations)
    _long_work(args, seconds, f"the study {study.name}", "--generations" if generations else "STUDY",
               generations or str(args.study))  # before the folder is made
    created = not out.exists()
    if out.is_dir() or not out.exists():  # a file there is the study driver's to refuse, or move aside (--force)
        from workbench.output import writable_folder
        writable_folder(out, "--out" if args.out is not None else f"{args.study}: study.output")
    print(f"workbench: {estimate}", file=sys.stderr)
    try:
        pool = _pool(args)
    except BaseException:  # no executor (the dask extra missing, a scheduler out of reach): no empty folder left
        if created:
            try:
                out.rmdir()  # only the empty folder this command made
            except OSError:
                pass
        raise
    if args.dask:
        print(f"workbench: evaluating on Dask at {pool.address} ({pool.n_workers} workers)", file=sys.stderr)
    try:
        result = run_study(study, out=out, force=args.force, progress=not args.no_progress, pool=pool,
                           generations=generations)
        try:
            write_study(result, figures=not args.no_figures, warnings=list(_WARNINGS))
        except OSError as exc:
            if exc.errno != 28:
                raise
            raise OSError(28, f"the disk is full while writing the study's outputs in {out}/: every evaluation is "
                              f"kept in {out / 'archive.sqlite'} ({len(result.archive_records)} records); free some "
                              "space and run the same command again to write the outputs (nothing is recomputed)")
    except BaseException as exc:
        if not _interrupted(exc):
            raise
        print(f"workbench: interrupted; every finished evaluation is in {out / 'archive.sqlite'}. "
              f"Run the same command again to resume.", file=sys.stderr)
        return 130
    finally:
        pool.close()
    try:
        _print_study(result, study, out, args.json)
    except BaseException as exc:
        if not _interrupted(exc):
            raise
        print(f"workbench: interrupted while printing the summary; the study's outputs in {out}/ are complete",
              file=sys.stderr)
        return 130
    return 0


def cmd_refine(args) -> int:
    from workbench.output import load_study_output, writable_folder, write_refinement
    from workbench.refine import refine_front
    points = require_int("--points", args.points, 1)
    saved = load_study_output(args.out_dir)
    writable_folder(args.out_dir, "STUDY_OUT_DIR")  # before the Ipopt and time-domain work, not after it
    study, front_X, front_F = saved.study, saved.front_X, saved.front_F
    realizations = (study.designs_of_interest["realizations"] if args.realizations is None
                    else require_int("--realizations", args.realizations, 2))
    log = (lambda msg: print(f"workbench: {msg}", file=sys.stderr))
    log(f"refining {min(points, len(front_X))} front point(s) of '{study.name}' by Ipopt ...")
    refinement = refine_front(study, front_X, front_F, points=points, minimise=args.minimise,
                              realizations=realizations, seed=study.designs_of_interest["seed"], log=log)
    write_refinement(args.out_dir, refinement)
    data = refinement.to_dict()
    if args.json:
        emit_json(data)
        return 0
    print(f"Ipopt refinement of '{study.name}': minimise {args.minimise}, {realizations}-realization paired check")
    print(f"{'point':>5} {'status':<28} {'it':>4} {'time':>6}  {'F1 start→refined':>20} {'F2':>19} "
          f"{'F3':>17}  dominates")
    for p in refinement.points:
        if p.time_start:
            cells = refined_cells(p.time_start, p.time_refined)
        else:
            cells = p.explanation
        print(f"{p.index:5d} {p.status:<28} {p.iterations:4d} {p.solve_time:5.2f}s  {cells}  "
              f"{'' if p.dominates_start is None else ('yes' if p.dominates_start else 'no')}")
    checked = [p for p in refinement.points if p.meets_constraints is not None]
    if checked:
        print(f"{sum(p.meets_constraints for p in checked)} of {len(checked)} refined designs meet the study's "
              f"constraints in the time domain (Ipopt does not see them)")
    print(f"{100 * data['dominating_fraction']:.0f} % of the refined points dominate their start; "
          f"written: refined.csv, refined.json, refined.png and a section of report.md in {args.out_dir}")
    return 0


def cmd_reference(args) -> int:
    from workbench.paper import NOT_REPRODUCED
    from workbench.reproduce import reproduce
    fidelity = _time_fidelity(args)
    print(f"workbench: reproducing Tables 8-11 with {fidelity.realizations} realization(s) ...", file=sys.stderr)
    rep = reproduce(fidelity=fidelity, conventions=_conventions(args))
    if args.json:
        emit_json(rep.to_dict())
        return 0
    print("Paper (Fossati et al. 2019) beside the workbench, reference design x_R")
    print(f"{fidelity.realizations} realization(s), seed {fidelity.seed}, initial state {args.initial}, b_r = 0.5 m "
          "(Table 5 prints 0.25 m; only 0.5 m reproduces Tables 10-11)")
    titles = {"10": "Table 10: natural frequencies", "8": "Table 8: RMS values over realizations",
              "9": "Table 9: objectives"}
    for table in ("10", "8", "9"):
        print()
        print(titles[table])
        print(f"  {'quantity':<34} {'paper':>12} {'workbench':>12} {'diff':>9}")
        for r in rep.table(table):
            mark = " *" if r.within is None else ("" if r.within else " !")
            print(f"  {r.quantity:<34} {r.paper:12.5g} {r.workbench:12.5g} {100 * r.relative_difference:8.2f}%{mark}")
    print()
    print("Table 11: mode shapes, largest |workbench - paper| per mode after sign alignment")
    print("  " + "  ".join(f"mode {j + 1}: {e:.1e}" for j, e in enumerate(rep.mode_shape_max_abs_error)))
    print()
    print("! outside its tolerance: the wheel-acceleration variances, from the aliasing of the paper's grid "
          "(docs/paper.md); the absolute-convention F2 variance: the paper's F2 variance is the signed convention's")
    print("* does not reproduce:")
    for key in ("F1", "F2"):
        print(f"  {key}: {NOT_REPRODUCED[key]}")
    print("  Starting from rest (--initial rest) adds a start-up transient: see docs/method.md, 'Time integration'.")
    return 0


def cmd_archive(args) -> int:
    from workbench.archive import check, salvage
    if args.action == "check":
        report = check(args.out_dir)
        ok = report["sqlite"] == "ok" and not report["damaged"]
        if args.json:
            emit_json({**report, "ok": ok})
        else:
            print(f"{report['archive']}: SQLite {report['sqlite']}; {report['intact']} of {report['records']} readable "
                  f"records intact" + (f"; damaged records {report['damaged']}" if report["damaged"] else ""))
            if not ok:
                print(f"run 'workbench archive salvage {args.out_dir}' to keep the intact records and resume")
        return 0 if ok else 2
    kept = salvage(args.out_dir)
    if args.json:
        emit_json(kept)
    elif kept["sound"]:
        print(f"{kept['archive']} is sound: all {kept['kept']} records intact; nothing to salvage, nothing changed")
    else:
        print(f"kept {kept['kept']} intact records in {kept['archive']} ({kept['lost']} readable but damaged "
              f"left behind); the damaged file is {kept['damaged_file']}. Run the same 'workbench optimize' "
              "command to resume.")
    return 0


def cmd_report(args) -> int:
    from workbench.output import load_study_output, write_html_report
    folder = Path(args.out_dir)
    if args.html:
        path = write_html_report(folder)
        if args.json:
            emit_json({**load_study_output(folder).summary, "written": str(path)})
        else:
            print(f"written: {path}")
        return 0
    if args.json:
        emit_json(load_study_output(folder).summary)  # study.json and the front validated, as refine reads them
        return 0
    if not (folder / "report.md").is_file():
        raise InputError("STUDY_OUT_DIR", str(folder), "a finished study's folder, with its report.md")
    print((folder / "report.md").read_text(encoding="utf-8"), end="")
    return 0


def cmd_sensitivity(args) -> int:
    from workbench.sobol import check_samples, sensitivity
    from workbench.study import load_study
    samples, seed = check_samples(args.samples), require_int("--seed", args.seed, 0)
    study = load_study(args.study)
    if args.plot is not None:
        from workbench.output import writable_folder
        writable_folder(args.plot, "--plot")  # before the work, not after it
    n = samples * (study.space.n_var + 2)
    fidelity = (study.fidelity if args.method == "time" and study.fidelity["method"] == "time" else
                {"method": "time", "realizations": study.designs_of_interest["realizations"]} if args.method == "time"
                else {"method": "frequency"})
    seconds = 0.0 if args.method == "surrogate" else n * _seconds_per_design(study, fidelity)
    print(f"workbench: {n} {args.method} evaluations of {study.name} for the Sobol indices"
          + (f", about {_duration(seconds)}" if seconds else "") + " ...", file=sys.stderr)
    _long_work(args, seconds, f"{n} {args.method} evaluations", "--samples", samples)
    from tqdm import tqdm
    with tqdm(total=n, desc="sensitivity", unit="sample", file=sys.stderr,
              disable=args.no_progress or seconds < 1.0) as bar:
        result = sensitivity(study, samples=samples, method=args.method, seed=seed, surrogate=args.surrogate,
                             progress=bar.update)
    out = result.to_dict()
    if args.plot is not None:
        from workbench import plotting
        from workbench.output import save_figure
        out["figure"] = str(save_figure(plotting.sensitivity_figure(result), Path(args.plot) / "sensitivity.png"))
    if args.json:
        emit_json(out)
        return 0
    print(f"Sobol indices of {study.name} ({args.method}, N = {samples}: {result.evaluations} evaluations in "
          f"{result.seconds['evaluation']:.1f} s)" + (f" over {len(result.conditions)} conditions"
                                                     if result.conditions else ""))
    print("first order S1 / total ST (± 95 % half-width)")
    print(f"{'input':<14} " + " ".join(f"{o:>22}" for o in result.outputs))
    for i, name in enumerate(result.inputs):
        print(f"{name:<14} " + " ".join(
            f"{result.S1[j, i]:6.3f}±{result.S1_conf[j, i]:.3f}/{result.ST[j, i]:5.3f}±{result.ST_conf[j, i]:.3f}"
            .rjust(22) for j in range(len(result.outputs))))
    if "figure" in out:
        print(f"figure: {out['figure']}")
    return 0
