"""Benchmark runner: every figure is a ratio against a baseline measured in the same run.

Sections
--------
road
    ms per road realization (4 wheel tracks, paper grid) by the workbench's exact FFT synthesis
    and by the direct harmonic sum; ``road_speedup`` is their ratio.
time_domain
    ms per design-realization of the workbench's Newmark records (5 001 steps, road synthesis
    and objectives included) in three batches: ``statistics`` (1 design × 50 realizations, what
    ``workbench evaluate`` runs), ``population`` (20 × 1, a generation of the paper study) and
    ``batch`` (16 × 4) and ``shared`` (16 × 50), with the engine ``evaluate`` picks and with the
    recurrence; and
    ``scipy.signal.lsim`` on the same state-space model and input (first-order hold, like the
    trapezoidal Newmark step). ``time_speedup`` is lsim over the statistics batch,
    ``time_speedup_population`` over the population batch.
study
    wall time of the paper study (20 × 30, serial) and of a 10 000-design frequency sweep.
scaling
    time-domain cost per design-realization for batches of 1, 10, 100, 1 000 designs and for
    records of 10, 50, 200 s.
memory
    peak RSS of the 10 000-design sweep (a fresh process; the sweep is chunked).
startup
    the process wall time of CLI commands (``--help``, ``modal``, ``evaluate --method frequency``)
    beside ``python -c "import numpy"``.
nonlinear
    the compiled Newmark-Newton stepper of the nonlinear car (class D at 20 m/s, asymmetric
    dampers, both stops, unilateral tyres) against ``scipy.integrate.solve_ivp`` (LSODA, rtol 1e-6)
    on the same model and input; ms per design-realization in batches of 16 × 4 and 16 × 16 (and
    16 × 4 from rest: without the periodic start's pre-roll); and the linear car's population
    (20 × 1) and 50 realizations from rest on the compiled recurrence, against the numpy recurrence
    (with the road synthesis of those 50 realizations alone).
coldstart
    the wall time of ``workbench warmup`` (cold and warm), the README's main job and the first nonlinear
    ``evaluate``, each in a subprocess with a fresh home and an empty kernel cache, beside the imports
    they cannot skip (benchmarks/coldstart.py).
control
    the controlled Newton stepper (each law) over the passive one on the same batch, and the bound's
    wall time on a 10 s window (benchmarks/control.py; about 3 min).
curves
    the nonlinear car on measured curves (the formula's sampled, and the dyno example) over the formula car
    on the same batch (benchmarks/curves.py).
surrogate
    plain against surrogate-assisted NSGA-II over 5 seeds (minutes; run only when named).
what_if
    ms per what-if update (the notebook's slider callback) against one time-domain realization.
frequency
    ms per design of the frequency-domain objectives (batch of 64, ``outputs='objectives'``) and
    of the full RMS table; ``frequency_speedup_vs_time`` is one workbench time-domain realization of
    the same design (the engine ``evaluate`` picks; ``..._vs_recurrence``: stepped) over it,
    ``frequency_speedup`` one lsim realization over it, and ``frequency_speedup_bound`` lsim over
    the three products the exact line sum cannot skip.

Timings take the best of several repeats (the least disturbed by other load on a shared machine), each
repeat with the result caches cleared (:func:`clear_result_caches`), so that it times the work it names.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np
from workbench.settings import TimeFidelity


def clear_result_caches() -> None:
    """Empty the caches that hold a computation's result rather than its plan: the synthesized road
    realizations (``workbench.profiles``' shared inputs, keyed by road, seed and realizations). A
    repeat that found its road there would time a dictionary look-up, not the synthesis it names.
    The plans (fold tables, line grids, CasADi maps) stay: every call of a user's session reuses them."""
    from workbench.profiles import _shared_random_inputs
    _shared_random_inputs.cache_clear()


def best_time(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time of ``number`` calls, over ``repeat`` repeats, in seconds per call. The result
    caches are cleared before each call (:func:`clear_result_caches`, outside the timing), so every
    timed call does its work."""
    fn()  # warm-up: plans, CasADi maps, compiled kernels
    best = np.inf
    for _ in range(repeat):
        elapsed = 0.0
        for _ in range(number):
            clear_result_caches()
            t0 = time.perf_counter()
            fn()
            elapsed += time.perf_counter() - t0
        best = min(best, elapsed / number)
    return best


def bench_road(road=None) -> dict:
    """ms per realization of the road's synthesis (``road``, default the paper's grid) by the exact FFT
    and by the direct harmonic sum."""
    from workbench.profiles import road_profile
    from workbench.road import Road
    road = road or Road()
    fast = best_time(lambda: road_profile(road, wheelbase=2.6, seed=1, realizations=1, method="fft"), repeat=7)
    slow = best_time(lambda: road_profile(road, wheelbase=2.6, seed=1, realizations=1, method="direct"), repeat=2)
    return {"fft_ms_per_realization": 1e3 * fast, "direct_ms_per_realization": 1e3 * slow,
            "road_speedup": slow / fast, "harmonics": road.n_harmonics, "samples": road.n_samples}


def _lsim_one(design, road) -> Callable[[], object]:
    """scipy.signal.lsim of the same model and the same road input (x_R, realization 0)."""
    import scipy.signal
    from workbench.profiles import road_profile
    from workbench.model import system_matrices
    s = system_matrices(design)
    M, C, K = s.M[0], s.C[0], s.K[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((8, 8)), np.eye(8)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((8, 8)), Minv @ np.hstack([s.B_disp[0], s.B_vel[0]])])
    Cm = np.hstack([np.eye(8), np.zeros((8, 8))])
    system = scipy.signal.StateSpace(A, B, Cm, np.zeros((8, 8)))
    prof = road_profile(road, wheelbase=2.6, seed=1, realizations=1)
    u = np.concatenate([prof.displacement[0], prof.velocity[0]]).T  # (n, 8)
    return lambda: scipy.signal.lsim(system, u, road.time, interp=True)


def bench_time_domain() -> dict:
    """Per design-realization cost of the time-domain objectives in the workbench's batches.

    ``statistics``: one design over 50 realizations (``workbench evaluate``, Tables 8-9);
    ``population``: 20 designs over one realization (a generation of the paper study);
    ``batch``: 16 designs × 4 realizations; ``shared``: 16 designs × 50 realizations (the
    designs of interest, a surrogate's training set). Each is timed with the engine ``evaluate`` picks
    (``auto``) and with the recurrence; the road synthesis and the objectives are included.
    """
    from workbench.evaluation import evaluate
    from workbench.road import Road
    from workbench.vehicle import Design
    road = Road()
    rng = np.random.default_rng(0)
    lsim = best_time(_lsim_one(Design(), road), repeat=5)
    population = Design().to_array() * rng.uniform(0.7, 1.3, (20, 6))
    sixteen = Design().to_array() * rng.uniform(0.7, 1.3, (16, 6))
    batches = {"statistics": (Design().to_array()[None], 50), "population": (population, 1),
               "batch": (sixteen, 4), "shared": (sixteen, 50)}
    out: dict = {"lsim_ms_per_realization": 1e3 * lsim, "steps": road.n_samples}
    for name, (X, R) in batches.items():
        n = X.shape[0] * R
        auto = best_time(lambda: evaluate(X, road=road, fidelity=TimeFidelity(realizations=R, seed=1)), repeat=5) / n
        rec = best_time(lambda: evaluate(X, road=road,
                                         fidelity=TimeFidelity(realizations=R, seed=1, engine="recurrence")),
                        repeat=3 if n <= 100 else 1) / n
        engine = evaluate(X, road=road, fidelity=TimeFidelity(realizations=R, seed=1)).engine
        out[name] = {"designs": X.shape[0], "realizations": R, "engine": engine,
                     "ms_per_design_realization": 1e3 * auto, "recurrence_ms_per_design_realization": 1e3 * rec,
                     "speedup_vs_lsim": lsim / auto, "recurrence_speedup_vs_lsim": lsim / rec}
    out["workbench_ms_single_realization"] = 1e3 * best_time(
        lambda: evaluate(Design(), road=road, fidelity=TimeFidelity(realizations=1, seed=1)), repeat=5)
    out["time_speedup"] = out["statistics"]["speedup_vs_lsim"]
    out["time_speedup_population"] = out["population"]["speedup_vs_lsim"]
    out["floor"] = _time_floor(road, lsim)
    return out


def _time_floor(road, lsim: float) -> dict:
    """Two steps no exact periodic record can skip, timed alone: the seeded phases of the two
    tracks with their e^{iψ} (2 × 2 820 cos and sin per realization), and one inverse FFT of N
    points per record whose maximum is needed (4 strokes, 4 wheel load factors)."""
    import scipy.fft
    from workbench.periodic import realization_amplitudes
    R, N = 50, road.period_samples
    phases = best_time(lambda: realization_amplitudes(road, 1, tuple(range(R))), repeat=5) / R
    spectra = np.ones((8, R, N // 2 + 1), dtype=complex)
    fft = best_time(lambda: scipy.fft.irfft(spectra, n=N, axis=-1), repeat=5) / R
    return {"phases_ms_per_realization": 1e3 * phases, "irfft_8_records_ms_per_design_realization": 1e3 * fft,
            "speedup_bound_one_design": lsim / (phases + fft), "speedup_bound_many_designs": lsim / fft}


def bench_frequency() -> dict:
    from workbench.frequency import frequency_evaluate
    from workbench.evaluation import evaluate
    from workbench.road import Road
    from workbench.vehicle import Design
    road = Road()
    rng = np.random.default_rng(0)
    designs = Design().to_array() * rng.uniform(0.7, 1.3, (64, 6))
    objectives = best_time(lambda: frequency_evaluate(designs, road=road, outputs="objectives"), repeat=5) / 64
    full = best_time(lambda: frequency_evaluate(designs, road=road, outputs="all"), repeat=3) / 64
    one_time = best_time(lambda: evaluate(Design(), road=road, fidelity=TimeFidelity(realizations=1, seed=1)), repeat=5)
    one_recurrence = best_time(lambda: evaluate(Design(), road=road,
                                                fidelity=TimeFidelity(realizations=1, seed=1, engine="recurrence")),
                               repeat=5)
    lsim = best_time(_lsim_one(Design(), road), repeat=3)
    floor = _frequency_floor(road)
    return {"ms_per_design_objectives": 1e3 * objectives, "ms_per_design_all_rms": 1e3 * full,
            "floor_ms_per_design": 1e3 * floor, "frequency_speedup_bound": lsim / floor,
            "time_domain_ms_one_realization": 1e3 * one_time, "lsim_ms_one_realization": 1e3 * lsim,
            "frequency_speedup_vs_time": one_time / objectives,
            "recurrence_ms_one_realization": 1e3 * one_recurrence,
            "frequency_speedup_vs_recurrence": one_recurrence / objectives,
            "frequency_speedup_vs_time_all_rms": one_time / full,
            "frequency_speedup": lsim / objectives, "batch": 64, "lines": road.n_harmonics}


def _frequency_floor(road) -> float:
    """The three products no exact modal line sum can skip, timed alone (s per design, batches of
    4): the modal responses 1/(iω_s − λ) of 16 modes on every line, the modal forces of both
    tracks (16 × 4 per line and track) and the six objective rows (6 × 16 per line and track)."""
    F, D = road.n_harmonics, 4
    rng = np.random.default_rng(0)
    d = rng.standard_normal((D, 16, F)) + 1j * rng.standard_normal((D, 16, F))
    force, basis = rng.standard_normal((D, 16, 4)) + 0j, rng.standard_normal((4, F)) + 0j
    rows, xi = rng.standard_normal((D, 6, 16)) + 0j, rng.standard_normal((D, 16, 2 * F)) + 0j

    def kernel():
        np.reciprocal(d)
        force @ basis
        force @ basis
        rows @ xi
    return best_time(kernel, repeat=7) / D


def bench_what_if() -> dict:
    """The notebook's slider update: one frequency-domain what-if of a design (objectives, PSD, bands)."""
    from workbench.evaluation import evaluate
    from workbench.vehicle import Design
    from workbench.whatif import what_if
    import io

    from workbench import plotting
    update = best_time(lambda: what_if(Design(k_seat=12000), road_class="D", speed=25.0), repeat=10)
    one_time = best_time(lambda: evaluate(Design(), fidelity=TimeFidelity(realizations=1, seed=1)), repeat=5)
    # slider to image, in the kernel: the analysis and a new figure rendered to PNG (what the
    # notebook did) against the analysis and the blitted WhatIfView (what it does)
    reference = what_if(Design(), road_class="D", speed=25.0)
    values = iter(np.linspace(9000, 20000, 1000))

    def full():
        fig = plotting.what_if_figure(what_if(Design(k_seat=next(values)), road_class="D", speed=25.0), reference)
        fig.savefig(io.BytesIO(), format="png", dpi=80)
    view = plotting.WhatIfView(what_if(Design(k_seat=12000), road_class="D", speed=25.0), reference)

    def blitted():
        view.update(what_if(Design(k_seat=next(values)), road_class="D", speed=25.0), reference)
        view.png()
    full_s, blit_s = best_time(full, repeat=5), best_time(blitted, repeat=10)
    return {"ms_per_update": 1e3 * update, "target_ms": 200.0,
            "time_domain_ms_one_realization": 1e3 * one_time, "speedup_vs_one_realization": one_time / update,
            "slider_to_png_new_figure_ms": 1e3 * full_s, "slider_to_png_blitted_view_ms": 1e3 * blit_s,
            "blit_speedup": full_s / blit_s, "target_slider_to_screen_ms": 250.0}


def bench_study() -> dict:
    """Wall time of the paper study (20 × 30, 1 realization, serial) and of a 10 000-design sweep."""
    import tempfile
    from pathlib import Path

    from workbench.optimize import run_study
    from workbench.parallel import SerialExecutor, frequency_sweep
    from workbench.study import load_study
    from workbench.vehicle import Design
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_study(load_study(root / "studies" / "paper.toml"), out=Path(tmp) / "paper", progress=False,
                        log=lambda m: None)
        paper = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    X = Design().to_array() * rng.uniform(0.6, 1.4, (10_000, 6))
    t0 = time.perf_counter()
    frequency_sweep(X, SerialExecutor())
    sweep = time.perf_counter() - t0
    return {"paper_study_s": paper, "paper_study_target_s": 60.0, "paper_study_generations": res.generations_run,
            "sweep_10000_designs_s": sweep, "sweep_ms_per_design": 1e3 * sweep / len(X)}


def bench_scaling() -> dict:
    """Time-domain cost per design-realization: of the recurrence as the batch grows (designs at one
    realization) and as the record grows, and of the engine ``evaluate`` picks as the
    realizations of one design grow."""
    from workbench.evaluation import evaluate
    from workbench.road import Road
    from workbench.vehicle import Design
    rng = np.random.default_rng(1)
    batch = {}
    for n in (1, 10, 100, 1000):
        X = Design().to_array() * rng.uniform(0.7, 1.3, (n, 6))
        t = best_time(lambda: evaluate(X, fidelity=TimeFidelity(realizations=1, seed=1, engine="recurrence")),
                      repeat=3 if n < 1000 else 1)
        batch[str(n)] = 1e3 * t / n
    record = {}
    for duration in (10.0, 50.0, 200.0):
        df = 1.0 / duration  # one road period = the record
        road = Road(duration=duration, df=df, f_min=df * max(1, round(0.22 / df)))
        X = Design().to_array() * rng.uniform(0.7, 1.3, (10, 6))
        t = best_time(lambda: evaluate(X, road=road,
                                       fidelity=TimeFidelity(realizations=1, seed=1, engine="recurrence")), repeat=2)
        record[f"{duration:g}s"] = {"ms_per_design_realization": 1e3 * t / 10, "samples": road.n_samples,
                                    "harmonics": road.n_harmonics}
    realizations = {}
    for R in (1, 4, 16, 64):  # one design: the periodic engine's per-design cost is shared by R
        t = best_time(lambda: evaluate(Design(), fidelity=TimeFidelity(realizations=R, seed=1)), repeat=3)
        realizations[str(R)] = {"ms_per_design_realization": 1e3 * t / R,
                                "engine": evaluate(Design(), fidelity=TimeFidelity(realizations=R, seed=1)).engine}
    return {"batch_ms_per_design_realization": batch, "record": record, "realizations": realizations}


def bench_memory() -> dict:
    """Peak resident memory of a 10 000-design frequency sweep, in a fresh process."""
    import subprocess
    # Linux keeps ru_maxrss across execve (the forked parent's peak would leak in), so the child
    # resets its high-water mark through /proc/self/clear_refs and reads VmHWM.
    code = ("import numpy as np, warnings; warnings.simplefilter('ignore');"
            "from workbench.parallel import SerialExecutor, frequency_sweep; from workbench.vehicle import Design;"
            "hwm = lambda: int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]);"
            "open('/proc/self/clear_refs', 'w').write('5');"
            "X = Design().to_array() * np.random.default_rng(0).uniform(0.6, 1.4, (10000, 6));"
            "base = hwm(); frequency_sweep(X, SerialExecutor()); print(base, hwm())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800, check=True)
    base, peak = map(int, out.stdout.split())  # kB
    return {"sweep_10000_peak_rss_mib": peak / 1024, "before_sweep_rss_mib": base / 1024, "target_mib": 1024}


def _nonlinear_rhs(design, vehicle, profile):
    """solve_ivp's right-hand side of the nonlinear car (the CasADi equation of motion), on the
    sampled road of ``profile`` (realization 0) interpolated linearly."""
    from workbench.nonlinear import casadi_equation_of_motion
    f, _ = casadi_equation_of_motion(design, vehicle)
    t_grid, disp, vel = profile.time, profile.displacement[0], profile.velocity[0]

    def rhs(t, state):
        ri = np.array([np.interp(t, t_grid, disp[j]) for j in range(4)])
        rdi = np.array([np.interp(t, t_grid, vel[j]) for j in range(4)])
        return np.asarray(f(state, ri, rdi)).ravel()
    return rhs


def bench_nonlinear() -> dict:
    """The nonlinear car (class D at 20 m/s; asymmetric dampers, both stops, unilateral tyres)."""
    import scipy.integrate

    from workbench.evaluation import evaluate
    from workbench.nonlinear import simulate_nonlinear
    from workbench.profiles import road_profile
    from workbench.road import Road
    from workbench.vehicle import Design, Vehicle
    vehicle = Vehicle(damper_ratio=3.0, bump_gap=0.03, bump_stiffness=1e5, rebound_gap=0.04, rebound_stiffness=8e4,
                      tyre_contact="unilateral")
    road = Road(road_class="D")
    X = Design().to_array() * np.random.default_rng(0).uniform(0.8, 1.2, (16, 6))
    short = Road(road_class="D", duration=5.0)  # LSODA on the same model and input, over 5 s
    profile = road_profile(short, wheelbase=vehicle.wheelbase, seed=1)
    rhs = _nonlinear_rhs(Design(), vehicle, profile)
    lsoda = best_time(lambda: scipy.integrate.solve_ivp(rhs, (0, short.duration), np.zeros(16), method="LSODA",
                                                        rtol=1e-6, atol=1e-9, t_eval=profile.time), repeat=1)
    one_short = best_time(lambda: simulate_nonlinear(Design(), road=short, vehicle=vehicle, seed=1, initial="rest"),
                          repeat=3)
    batch = best_time(lambda: evaluate(X, road=road, vehicle=vehicle, fidelity=TimeFidelity(seed=1, realizations=4)),
                      repeat=3)
    batch16 = best_time(lambda: evaluate(X, road=road, vehicle=vehicle,
                                         fidelity=TimeFidelity(seed=1, realizations=16)), repeat=2)
    rest_batch = best_time(lambda: evaluate(X, road=road, vehicle=vehicle,
                                            fidelity=TimeFidelity(seed=1, realizations=4, initial="rest")),
                           repeat=3)
    contacts = evaluate(X, road=road, vehicle=vehicle, fidelity=TimeFidelity(seed=1, realizations=4)).contacts
    pop = Design().to_array() * np.random.default_rng(1).uniform(0.6, 1.4, (20, 6))
    # 15 repeats each: a call of the compiled batch takes about 12 ms, and on a shared machine the
    # best of 5 still varied by a third between runs
    linear_rec = best_time(lambda: evaluate(pop, fidelity=TimeFidelity(realizations=1, seed=1, engine="recurrence")),
                           repeat=15)
    linear_compiled = best_time(lambda: evaluate(pop, fidelity=TimeFidelity(realizations=1, seed=1, engine="compiled")),
                                repeat=15)
    linear_newton = best_time(lambda: evaluate(pop, fidelity=TimeFidelity(realizations=1, seed=1, engine="nonlinear")),
                              repeat=3)
    rest_rec = best_time(lambda: evaluate(Design(), fidelity=TimeFidelity(realizations=50, seed=1, initial="rest",
                                                                          engine="recurrence")),
                         repeat=15)
    rest_compiled = best_time(lambda: evaluate(Design(), fidelity=TimeFidelity(realizations=50, seed=1, initial="rest",
                                                                               engine="compiled")),
                              repeat=15)
    rest_road = best_time(lambda: road_profile(Road(), wheelbase=vehicle.wheelbase, seed=1, realizations=50), repeat=5)
    return {
        "lsoda_5s_ms": 1e3 * lsoda, "workbench_5s_one_realization_ms": 1e3 * one_short,
        "speedup_vs_lsoda": lsoda / one_short, "target_speedup_vs_lsoda": 100,
        "batch_16x4_ms_per_design_realization": 1e3 * batch / 64, "target_ms_per_design_realization": 1.0,
        "batch_16x16_ms_per_design_realization": 1e3 * batch16 / 256,
        "batch_16x4_from_rest_ms_per_design_realization": 1e3 * rest_batch / 64,
        "batch_airborne_fraction": float(contacts.airborne_fraction.mean()),
        "batch_bump_fraction": float(contacts.bump_fraction.mean()),
        "batch_newton_iterations_per_step": float(contacts.newton_iterations.mean()),
        "linear_population_20x1_recurrence_ms_per_design": 1e3 * linear_rec / 20,
        "linear_population_20x1_compiled_ms_per_design": 1e3 * linear_compiled / 20,
        "linear_population_20x1_newton_ms_per_design": 1e3 * linear_newton / 20,
        "linear_population_speedup": linear_rec / linear_compiled,
        "target_linear_population_ms_per_design": 0.5,
        "rest_50_recurrence_ms": 1e3 * rest_rec, "rest_50_compiled_ms": 1e3 * rest_compiled,
        "rest_50_road_synthesis_ms": 1e3 * rest_road,
        "rest_speedup": rest_rec / rest_compiled, "target_rest_speedup": 10,
    }


def bench_startup() -> dict:
    """What a CLI user waits for: the process wall time of each command (best of 5), beside
    ``python -c "import numpy"`` run the same way (the floor of any numpy program)."""
    import subprocess
    import time as _time

    def wall(argv: list[str]) -> float:
        best = np.inf
        for _ in range(5):
            t0 = _time.perf_counter()
            subprocess.run(argv, capture_output=True, check=True)
            best = min(best, _time.perf_counter() - t0)
        return best
    cli = [sys.executable, "-m", "workbench"]
    base = wall([sys.executable, "-c", "import numpy"])
    out = {"import_numpy_s": base}
    for name, args in (("help", ["--help"]), ("modal", ["modal", "--json"]), ("reference_help", ["reference", "--help"]),
                       ("evaluate_frequency", ["evaluate", "--method", "frequency", "--json"])):
        t = wall(cli + args)
        out[f"{name}_s"] = t
        out[f"{name}_over_numpy"] = t / base
    out["target_start_s"] = 0.5
    out["target_evaluate_frequency_s"] = 0.6
    return out


def bench_sensitivity() -> dict:
    """Sobol indices over the paper's design space (N = 512: 4096 frequency-domain designs) against the
    same designs evaluated in one frequency_evaluate batch: the ratio is what the study layer and SALib add."""
    from workbench.frequency import frequency_evaluate
    from workbench.sobol import sensitivity
    from workbench.study import load_study
    study = load_study(Path(__file__).resolve().parents[1] / "studies" / "paper.toml")
    t0 = time.perf_counter()
    result = sensitivity(study, samples=512)
    wall = time.perf_counter() - t0
    X = np.random.default_rng(0).uniform(study.space.lower, study.space.upper, (result.evaluations, 6))
    t0 = time.perf_counter()
    frequency_evaluate(X, road=study.road, vehicle=study.vehicle)
    batch = time.perf_counter() - t0
    return {"wall_s": wall, "evaluations": result.evaluations, "evaluation_s": result.seconds["evaluation"],
            "analysis_s": result.seconds["analysis"], "frequency_batch_s": batch, "ratio_to_batch": wall / batch,
            "target_s": 30.0}


def bench_coldstart() -> dict:
    """Each command a newcomer first runs, in a fresh home with an empty kernel cache (benchmarks/coldstart.py)."""
    from benchmarks.coldstart import run
    return run()


def bench_control() -> dict:
    """The controlled stepper against the passive one, and the bound's Ipopt solves (benchmarks/control.py)."""
    from benchmarks.control import run
    return run()


def bench_curves() -> dict:
    """Measured curves against the formulas they replace, in the Newton stepper (benchmarks/curves.py)."""
    from benchmarks.curves import bench_curves as run
    return run()


def bench_surrogate() -> dict:
    """Plain against surrogate-assisted NSGA-II over 5 seeds (several minutes; see benchmarks/surrogate.py)."""
    from benchmarks.surrogate import run
    return run()


SECTIONS: dict[str, Callable[[], dict]] = {
    "road": bench_road,
    "time_domain": bench_time_domain,
    "frequency": bench_frequency,
    "what_if": bench_what_if,
    "study": bench_study,
    "scaling": bench_scaling,
    "memory": bench_memory,
    "nonlinear": bench_nonlinear,
    "startup": bench_startup,
    "sensitivity": bench_sensitivity,
    "coldstart": bench_coldstart,
    "control": bench_control,
    "curves": bench_curves,
    "surrogate": bench_surrogate,
}


def run(sections: list[str] | None = None) -> dict:
    import os
    import platform
    out: dict = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                             "numpy": np.__version__}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in sections or list(SECTIONS):
            print(f"benchmarks: {name} ...", file=sys.stderr)
            out[name] = SECTIONS[name]()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--only", nargs="+", choices=list(SECTIONS),
                        help="run only these sections (the slow 'surrogate' study runs only when named)")
    args = parser.parse_args(argv)
    result = run(args.only or [s for s in SECTIONS if s != "surrogate"])
    if args.json:
        print(json.dumps(result))
    else:
        for section, values in result.items():
            print(f"[{section}]")
            for k, v in values.items():
                print(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
    return 0
