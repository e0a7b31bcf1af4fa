"""The nonlinear car: element laws, the compiled Newmark-Newton stepper against the recurrence and
against an independent integrator (scipy's Radau), and the physics the elements must show."""

import dataclasses
import warnings

import numpy as np
import pytest
import scipy.integrate
from numpy.testing import assert_allclose, assert_array_equal

from workbench import Design, InputError, Vehicle
from workbench.evaluation import evaluate
from workbench.comfort import COMFORT_KEYS, ComfortMetrics
from workbench.errors import NyquistWarning
from workbench.compiled import PREROLL_TOLERANCE, periodic_start, preroll_lengths
from workbench.kernels.laws import branch_code, suspension_force, tyre_force
from workbench.nonlinear import casadi_equation_of_motion, nonlinear_evaluation, simulate_nonlinear, step_records
from workbench.periodic import realization_amplitudes
from workbench.profiles import road_profile_parts
from workbench.road import Road, RoadEvent
from workbench.timedomain import newmark_recurrence, record_metrics, record_peaks, simulate
from workbench.transfer import responses, road_lines
from workbench.elements import CORNER_WIDTH, element_laws, symbolic_laws
from workbench.model import system_matrices
from workbench.vehicle import as_design_array
from workbench.settings import TimeFidelity

STOPS = dict(bump_gap=0.03, bump_stiffness=1e5, bump_stiffness_cubic=2e7, rebound_gap=0.04, rebound_stiffness=8e4)
FULL = Vehicle(damper_ratio=3.0, damper_knee_velocity=0.25, damper_knee_slope=0.4, tyre_contact="unilateral", **STOPS)


def test_compiled_laws_equal_the_symbolic_laws():
    # One source (workbench.elements.LAWS), evaluated three ways: numba's compiled code, CasADi's SX
    # graph of the transformed source and plain Python must give the same forces, tangents and branches
    # on a grid of states spanning every branch (rebound/compression, knee, both stops, lift-off). 1e-12
    # relative: CasADi's virtual machine and LLVM may order or fuse the same operations differently.
    from workbench.elements import suspension_branch, suspension_law
    laws = element_laws()
    q = FULL.corner_parameters()[0]
    for f in np.linspace(-0.08, 0.08, 33) + 1e-4 * np.pi:
        for v in np.linspace(-1.2, 1.2, 25) + 1e-3 * np.e:
            want = [float(x) for x in laws.suspension(f, v, 15000.0, 2500.0, q)]
            got = suspension_force(f, v, 15000.0, 2500.0, q)
            assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=f"f={f}, v={v}")
            assert branch_code(f, v, q, False)[0] == suspension_branch(f, v, q)  # compiled = as written
            # as written, in Python: 1e-15, as Python's e_b ** 3 is libm's pow and numba's a product
            assert_allclose(got, suspension_law(f, v, 15000.0, 2500.0, q), rtol=1e-15, atol=1e-12)
    for d in np.linspace(-0.03, 0.03, 41) + 1e-5 * np.pi:
        for dd in (-0.5, 0.0, 0.7):
            want = [float(x) for x in laws.tyre(d, dd, 250e3, 150.0, 3000.0, 1.0)]
            assert_allclose(tyre_force(d, dd, 250e3, 150.0, 3000.0, 1.0), want, rtol=1e-12, atol=1e-9)


def test_the_laws_tangents_are_the_derivatives_of_their_forces():
    # The tangents are written beside the forces in the table; CasADi's algorithmic derivative of each
    # force is a second method. 1e-12 relative: both are exact within a branch (the grid avoids the
    # kinks, where a one-sided tangent is a convention), so only rounding separates them.
    import casadi as ca
    symbolic = symbolic_laws()
    suspension_law, tyre_law = symbolic["suspension_law"], symbolic["tyre_law"]
    f, v, k, c, q = ca.SX.sym("f"), ca.SX.sym("v"), ca.SX.sym("k"), ca.SX.sym("c"), ca.SX.sym("q", CORNER_WIDTH)
    F, dF_df, dF_dv = suspension_law(f, v, k, c, q)
    check = ca.Function("check", [f, v, k, c, q], [dF_df, ca.jacobian(F, f), dF_dv, ca.jacobian(F, v)])
    d, dd, kt, ct, G, u = (ca.SX.sym(n) for n in ("d", "dd", "kt", "ct", "G", "u"))
    T, dT_dd, dT_ddd = tyre_law(d, dd, kt, ct, G, u)
    check_tyre = ca.Function("check_tyre", [d, dd, kt, ct, G, u], [dT_dd, ca.jacobian(T, d), dT_ddd,
                                                                    ca.jacobian(T, dd)])
    engaged = set()
    for q_values in (FULL.corner_parameters()[0], Vehicle().corner_parameters()[0]):
        for x in np.linspace(-0.08, 0.08, 33) + 1e-4 * np.pi:
            for rate in np.linspace(-1.2, 1.2, 25) + 1e-3 * np.e:
                table_df, ad_df, table_dv, ad_dv = (float(a) for a in check(x, rate, 15000.0, 2500.0, q_values))
                assert_allclose([table_df, table_dv], [ad_df, ad_dv], rtol=1e-12, err_msg=f"f={x}, v={rate}")
                engaged.add(int(branch_code(x, rate, q_values, False)[0]))
    assert engaged >= {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}  # every branch of the suspension law was checked
    for x in np.linspace(-0.03, 0.03, 41) + 1e-5 * np.pi:
        for rate in (-0.5, 0.0, 0.7):
            a = [float(v) for v in check_tyre(x, rate, 250e3, 150.0, 3000.0, 1.0)]
            assert_allclose(a[0::2], a[1::2], rtol=1e-12, err_msg=f"delta={x}")


def test_an_absent_knee_or_stop_never_reaches_the_force():
    # An absent knee or stop is an infinite knee velocity or gap: its unselected branch is 0 × inf =
    # NaN, which the laws' select must drop (exactly: the default car is the paper's linear element).
    q = Vehicle().corner_parameters()[0]
    laws = element_laws()
    for f, v in ((0.03, 0.4), (-0.03, -0.4), (0.0, 0.0)):
        exact = 15000.0 * f + 2500.0 * v
        assert suspension_force(f, v, 15000.0, 2500.0, q) == (exact, 15000.0, 2500.0)
        assert [float(x) for x in laws.suspension(f, v, 15000.0, 2500.0, q)] == [exact, 15000.0, 2500.0]


def test_default_laws_are_the_linear_elements():
    q = Vehicle().corner_parameters()[0]
    F, df, dv = suspension_force(0.012, -0.3, 15000.0, 2500.0, q)
    assert (F, df, dv) == pytest.approx((15000 * 0.012 - 2500 * 0.3, 15000, 2500), rel=1e-15)
    assert branch_code(0.012, -0.3, q, False) == (0, False)  # symmetric, no knee, no stop: one branch


def test_linear_car_equals_the_recurrence():
    # Newton on linear laws is one exact solve per step: the same Newmark records as the recurrence,
    # to rounding (1e-10 relative leaves room for the other order of operations; observed 2e-14).
    x = [Design(), Design(k_seat=9000, c_front=1500)]
    for initial in ("periodic", "rest"):
        resp, contacts = simulate_nonlinear(x, seed=3, realizations=2, initial=initial)
        ref = simulate(x, seed=3, realizations=2, initial=initial)
        for name in ("z", "zdot", "zddot", "stroke", "wheel_load_factor"):
            a, b = getattr(resp, name), getattr(ref, name)
            assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max(), err_msg=f"{name}, {initial}")
        assert np.all(contacts.airborne_fraction == 0) and np.all(contacts.bump_fraction == 0)
    ev = evaluate(x, fidelity=TimeFidelity(seed=3, realizations=2, engine="nonlinear"))
    ref = evaluate(x, fidelity=TimeFidelity(seed=3, realizations=2, engine="recurrence"))
    assert_allclose(ev.objectives(), ref.objectives(), rtol=1e-10)



def test_statistics_in_the_kernel_equal_those_of_the_records():
    # nonlinear_evaluation accumulates sums of squares, extremes and contact counts as it steps; the
    # records' numpy statistics are the independent method. Summation order differs (sequential
    # against pairwise): 1e-12 relative. Counts and extremes are the same samples: exactly equal.
    road = Road(road_class="D", events=(RoadEvent("hump", at=30.0, height=0.06, length=3.0),))
    x = [Design(), Design(k_front=12000, c_rear=1800)]
    for vehicle in (FULL, Vehicle()):
        metrics, contacts, iso, peaks = nonlinear_evaluation(x, road=road, vehicle=vehicle, seed=2, realizations=2,
                                                             comfort=True)
        response, want_contacts = simulate_nonlinear(x, road=road, vehicle=vehicle, seed=2, realizations=2)
        want = record_metrics(response, road.dt)
        for f in dataclasses.fields(want):
            assert_allclose(getattr(metrics, f.name), getattr(want, f.name), rtol=1e-12, err_msg=f.name)
        for f in dataclasses.fields(want_contacts):
            assert_array_equal(getattr(contacts, f.name), getattr(want_contacts, f.name), err_msg=f.name)
        want_peaks = record_peaks(response)  # the records' strokes are S z by BLAS: an ulp apart
        for f in dataclasses.fields(want_peaks):
            assert_allclose(getattr(peaks, f.name), getattr(want_peaks, f.name), rtol=1e-14, err_msg=f.name)
        want_iso = ComfortMetrics.from_records(response.seat_acceleration, response.zddot[:, :, 2],
                                               response.zddot[:, :, 3], road.dt, periodic=False)
        for key in COMFORT_KEYS:
            assert_allclose(getattr(iso, key), getattr(want_iso, key), rtol=1e-12, err_msg=key)
    assert contacts.bump_fraction.max() == 0 and want_contacts.airborne_fraction.max() == 0  # the linear car
    assert nonlinear_evaluation(x, road=road, vehicle=FULL, seed=2)[1].bump_fraction.max() > 0


@pytest.mark.parametrize("threads", [1, 3, 7])
def test_the_numbers_do_not_depend_on_the_thread_count(monkeypatch, threads):
    # Each (design, realization) pair is stepped on its own, whichever thread runs its chunk: the
    # statistics are bit-identical for any chunking (7 threads: more than the 6 pairs).
    import workbench._numba as kernels
    road = Road(road_class="D", duration=10.0)
    x = [Design(), Design(k_front=12000, c_rear=1800), Design(c_seat=150)]
    for vehicle in (FULL, Vehicle()):
        want = nonlinear_evaluation(x, road=road, vehicle=vehicle, seed=5, realizations=2)
        monkeypatch.setattr(kernels, "THREADS", threads)
        got = nonlinear_evaluation(x, road=road, vehicle=vehicle, seed=5, realizations=2)
        monkeypatch.undo()
        for part_got, part_want in zip(got[:2], want[:2]):
            for f in dataclasses.fields(part_want):
                assert_array_equal(getattr(part_got, f.name), getattr(part_want, f.name), err_msg=f.name)


def test_an_interrupted_chunk_does_not_wait_for_a_worker_that_cannot_finish(monkeypatch):
    # The hang found by interrupting studies at random: the Ctrl-C left llvmlite's lock taken on
    # this thread, and the worker compiling the same kernel waited for it for ever. in_chunks must
    # raise the interrupt at once, while the worker still waits.
    import threading

    import workbench._numba as kernels
    monkeypatch.setattr(kernels, "THREADS", 2)
    lock, worker_started, worker_done = threading.Lock(), threading.Event(), threading.Event()

    def kernel(lo, hi):
        if lo == 0:
            assert worker_started.wait(60)  # the worker's chunk runs (a chunk not started is cancelled)
            raise KeyboardInterrupt
        worker_started.set()
        lock.acquire(timeout=60)  # the worker's wait (bounded, so a failure cannot hang the suite)
        worker_done.set()

    lock.acquire()  # held by this thread, as llvmlite's lock was after the interrupt
    with pytest.raises(KeyboardInterrupt):
        kernels.in_chunks(kernel, 2)
    assert not worker_done.is_set()  # raised before the worker got the lock
    lock.release()
    assert worker_done.wait(60)


@pytest.mark.parametrize("road, initial", [
    (Road(), "periodic"), (Road(), "rest"), (Road(duration=60.0), "periodic"), (Road(df=0.03, duration=10.0), "rest"),
    (Road(road_class="D", events=(RoadEvent("pothole", at=20.0, height=0.04, length=0.6),)), "periodic"),
], ids=["paper", "rest", "longer-than-a-period", "not-periodic", "event"])
def test_the_compiled_recurrence_equals_the_numpy_recurrence(road, initial):
    # The same Newmark recurrence in its effective-stiffness form, and its periodic start from a
    # pre-roll over the end of the period: 1e-10 relative is the acceptance figure (observed
    # 2e-14). The corner of the bounds with the slowest mode (soft, lightly damped seat) is included.
    x = [Design(), Design(k_seat=7500, c_seat=75, c_front=1250, c_rear=1250)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        got = evaluate(x, road=road, fidelity=TimeFidelity(seed=4, realizations=3, initial=initial, engine="compiled"),
                       comfort=True)
        want = evaluate(x, road=road,
                        fidelity=TimeFidelity(seed=4, realizations=3, initial=initial,
                                              engine="recurrence"), comfort=True)
    assert got.engine == "compiled"
    for f in dataclasses.fields(want.metrics):
        b = getattr(want.metrics, f.name)
        assert_allclose(getattr(got.metrics, f.name), b, rtol=1e-10, atol=1e-10 * np.abs(b).max(), err_msg=f.name)
    for key in ("a_w", "vdv", "mtvv", "a_roll", "a_pitch"):
        assert_allclose(getattr(got.comfort, key), getattr(want.comfort, key), rtol=1e-10, err_msg=key)
    if not road.stationary:
        assert_allclose(got.peaks.stroke, want.peaks.stroke, rtol=1e-10)


@pytest.mark.parametrize("road", [Road(road_class="D"), Road(road_class="D", f_min=0.3, df=0.1, duration=10.0)],
                         ids=["paper-grid", "10-s-period"])
def test_the_pre_roll_start_is_the_periodic_state_of_the_transfer_function(road):
    # The periodic state at t = 0 two independent ways: the compiled linear part stepped over the end
    # of the period from rest, and the road's seeded lines through the recurrence's own transfer
    # function (workbench.transfer). PREROLL_TOLERANCE (1e-13) bounds the first's error; 1e-12 of the
    # state's scale leaves room for the rounding of the line sum. On the 10 s period the pre-roll
    # (about 29 s for the soft seat) wraps around the period three times.
    x = as_design_array([Design(), Design(k_seat=7500, c_seat=75, c_front=1250, c_rear=1250)])
    vehicle = FULL  # its linear part starts the record
    system = system_matrices(x, vehicle)
    profile, random = road_profile_parts(road, wheelbase=vehicle.wheelbase, seed=6, realizations=[0, 3])
    got = periodic_start(system, vehicle, random, road.period_samples, road.dt)
    Y, rows = responses(system, road_lines(road, vehicle.linear_part(), "newmark"), "state")
    a = realization_amplitudes(road, 6, (0, 3)).reshape(2, -1).T
    want = np.concatenate([(Y[:, rows["z"]] @ a).real, (Y[:, rows["zdot"]] @ a).real], axis=1).transpose(0, 2, 1)
    scale = np.abs(want).max(axis=(0, 1))
    assert np.all(np.abs(got - want) <= 1e-12 * scale), (np.abs(got - want) / scale).max()
    if road.period_samples == 1000:
        assert preroll_lengths(system, road.dt, road.period_samples).max() > 2 * road.period_samples


def test_the_pre_roll_lengths_are_where_the_free_response_has_decayed():
    # preroll_lengths finds n by squaring and bisection; numpy's matrix_power, step by step, checks it:
    # ‖Φⁿ‖_F at or below the tolerance and ‖Φⁿ⁻¹‖_F above it (the norm decays monotonically here).
    # 1e-4 of relative slack on each side: the two ways of forming Φⁿ round differently (by about 1e-14).
    x = as_design_array([Design(), Design(k_seat=7500, c_seat=75, c_front=1250, c_rear=1250)])
    system = system_matrices(x, FULL)
    road = Road()
    n = preroll_lengths(system, road.dt, road.period_samples)
    Phi = newmark_recurrence(system.M, system.C, system.K, np.concatenate([system.B_disp, system.B_vel], -1), road.dt)[0]
    for d in range(2):
        assert np.linalg.norm(np.linalg.matrix_power(Phi[d], int(n[d]))) <= PREROLL_TOLERANCE * 1.0001
        assert np.linalg.norm(np.linalg.matrix_power(Phi[d], int(n[d]) - 1)) > PREROLL_TOLERANCE * 0.9999
    assert 1000 < n.min() and n.max() < 10 * road.period_samples  # seconds of a damped car, not a period's worth


# -- an independent integrator ---------------------------------------------------------------------

T_END = 1.0
FREQS = np.array([0.9, 1.7, 3.1, 11.0, 15.5])
AMPS = np.array([0.035, 0.02, 0.01, 0.0015, 0.001])
PHASES = np.random.default_rng(7).uniform(0, 2 * np.pi, (4, FREQS.size))


def road(t):
    arg = 2 * np.pi * FREQS[None, :, None] * np.atleast_1d(t)[None, None, :] + PHASES[:, :, None]
    return (AMPS[None, :, None] * np.cos(arg)).sum(axis=1), \
        (-AMPS[None, :, None] * 2 * np.pi * FREQS[None, :, None] * np.sin(arg)).sum(axis=1)


def radau(vehicle, design=Design()):
    """The equation of motion with the CasADi laws, integrated by Radau at tight tolerances (with
    the exact Jacobian of the same CasADi expression)."""
    f, jac = casadi_equation_of_motion(design, vehicle)

    def rhs(t, y):
        r, rd = road(t)
        return np.asarray(f(y, r[:, 0], rd[:, 0])).ravel()

    def jacobian(t, y):
        r, rd = road(t)
        return np.asarray(jac(y, r[:, 0], rd[:, 0]))

    t = np.linspace(0, T_END, 201)  # every 5 ms: a multiple of each Newmark step below
    sol = scipy.integrate.solve_ivp(rhs, (0, T_END), np.zeros(16), method="Radau", t_eval=t, rtol=1e-9,
                                    atol=1e-12, jac=jacobian)  # far below Newmark's error (1e-4 of the motion)
    assert sol.success
    return t, sol.y[:8]


def newmark(vehicle, dt, design=Design()):
    n = int(round(T_END / dt)) + 1
    r, rd = road(np.arange(n) * dt)
    rec = step_records(system_matrices(design, vehicle), vehicle, r[None], rd[None], dt)
    every = int(round((T_END / 200) / dt))
    return rec.z[0, 0][:, ::every]


@pytest.mark.slow
def test_second_order_convergence_where_the_forces_are_smooth():
    # A symmetric damper and a purely cubic bump stop (a C² force law): Newmark's error falls with
    # dt², so halving dt divides it by 4 (3.5-4.5 allows the next term of the expansion).
    smooth = Vehicle(bump_gap=0.02, bump_stiffness_cubic=3e7)
    t, ref = radau(smooth)
    e1 = np.abs(newmark(smooth, 1e-3) - ref).max()
    e2 = np.abs(newmark(smooth, 5e-4) - ref).max()
    assert 3.5 < e1 / e2 < 4.5, (e1, e2)


@pytest.mark.slow
def test_every_element_against_radau():
    # Asymmetric digressive dampers, both stops and lift-off, all engaged by this input (bump 14 %,
    # rebound 5 %, airborne 4 % of the samples). Newmark's dt² phase error accumulates to
    # ω t (ω dt)²/12 ≈ 6e-3 rad on the 16 Hz wheel hop over the second at dt = 2.5e-4 s, a small share
    # of each DOF's motion: 5e-4 of the largest excursion bounds it (observed at most 8e-5), and the
    # elements change the response by far more (checked last).
    t, ref = radau(FULL)
    got = newmark(FULL, 2.5e-4)
    scale = np.abs(ref).max(axis=1, keepdims=True)
    assert np.all(np.abs(got - ref) <= 5e-4 * scale), (np.abs(got - ref) / scale).max(axis=1)
    lin_t, lin = radau(Vehicle())
    assert np.abs(lin - ref).max() > 50 * np.abs(got - ref).max()  # the elements matter far beyond the error


# -- physics ---------------------------------------------------------------------------------------

def test_a_unilateral_tyre_never_pulls():
    resp, contacts = simulate_nonlinear(Design(), road=Road(road_class="E", speed=30.0, duration=10.0),
                                        vehicle=Vehicle(tyre_contact="unilateral"), seed=1, realizations=2)
    G = system_matrices(Design()).static_load[0]
    assert np.all(resp.wheel_load + G[None, None, :, None] >= -1e-9 * G.max())  # total tyre force >= 0
    assert resp.wheel_load_factor.min() >= -1 - 1e-12 and resp.wheel_load_factor.min() == pytest.approx(-1.0)
    assert contacts.airborne_fraction.max() > 0 and contacts.lift_offs.max() >= 1


def test_rough_roads_lift_wheels_and_smooth_ones_do_not():
    v = Vehicle(tyre_contact="unilateral")
    rough = evaluate(Design(), road=Road(road_class="E", speed=30.0), vehicle=v,
                     fidelity=TimeFidelity(realizations=2, seed=1))
    smooth = evaluate(Design(), road=Road(road_class="A", speed=10.0), vehicle=v,
                      fidelity=TimeFidelity(realizations=2, seed=1))
    assert rough.contacts.airborne_fraction.sum() > 0 and rough.contacts.lift_offs.sum() > 0
    assert smooth.contacts.airborne_fraction.sum() == 0 and smooth.contacts.lift_offs.sum() == 0


def test_a_stop_beyond_the_largest_stroke_changes_nothing():
    road = Road(road_class="C", duration=10.0)
    lin, _ = simulate_nonlinear(Design(), road=road, seed=2, realizations=1)
    far = Vehicle(bump_gap=1.0, bump_stiffness=1e6, rebound_gap=1.0, rebound_stiffness=1e6)
    got, contacts = simulate_nonlinear(Design(), road=road, vehicle=far, seed=2, realizations=1)
    assert np.abs(lin.stroke).max() < 0.2  # far inside the 1 m gaps
    assert np.array_equal(got.z, lin.z) and contacts.bump_fraction.max() == 0


def test_asymmetric_dampers_pull_the_body_down():
    # Rebound stiffer than compression: the damper force averages to a pull on extension, which
    # the springs balance with a lower mean body position (jacking down); r < 1 jacks up.
    road = Road(road_class="D", duration=20.0)
    means = {}
    for r in (1 / 3, 1.0, 3.0):
        resp, _ = simulate_nonlinear(Design(), road=road, vehicle=Vehicle(damper_ratio=r), seed=4, realizations=2,
                                     initial="rest")
        means[r] = resp.z[0, :, 1, 500:].mean()  # heave, after the first 5 s
    spread = abs(means[3.0] - means[1 / 3])
    assert means[3.0] < means[1.0] < means[1 / 3] and spread > 1e-3, means  # millimetres, not noise


def test_stops_limit_the_stroke_on_class_d():
    road = Road(road_class="D", duration=20.0)
    lin, _ = simulate_nonlinear(Design(), road=road, seed=5, realizations=2)
    stops, contacts = simulate_nonlinear(Design(), road=road, vehicle=Vehicle(**STOPS), seed=5, realizations=2)
    assert stops.stroke.min() > lin.stroke.min() and stops.stroke.max() < lin.stroke.max()
    assert contacts.bump_fraction.max() > 0 and contacts.rebound_fraction.max() > 0


# -- where the nonlinear car goes, and where it may not ---------------------------------------------

def test_linear_analyses_refuse_a_nonlinear_vehicle():
    from workbench.nlp import casadi_objectives
    for call in (lambda: casadi_objectives(vehicle=FULL), lambda: simulate(Design(), vehicle=FULL),
                 lambda: evaluate(Design(), vehicle=FULL, fidelity=TimeFidelity(engine="periodic", realizations=2)),
                 lambda: evaluate(Design(), vehicle=FULL, fidelity=TimeFidelity(engine="compiled", realizations=2)),
                 lambda: nonlinear_evaluation(Design(), vehicle=FULL, newton=False)):
        with pytest.raises(InputError, match="vehicle|engine"):
            call()
    assert evaluate(Design(), vehicle=FULL, fidelity=TimeFidelity(realizations=2),
                    road=Road(duration=5.0)).engine == "nonlinear"


@pytest.mark.parametrize("changes, key", [
    (dict(bump_gap=0.03), "bump_gap"), (dict(rebound_stiffness=1e5), "rebound_gap"),
    (dict(damper_knee_slope=0.5), "damper_knee_slope"), (dict(tyre_contact="sticky"), "tyre_contact"),
    (dict(damper_ratio=0.0), "damper_ratio"), (dict(bump_gap=-0.01, bump_stiffness=1e5), "bump_gap"),
])
def test_element_parameters_are_validated(changes, key):
    with pytest.raises(InputError, match=key):
        Vehicle(**changes)


def test_the_symbolic_reading_of_an_if_block_keeps_python_s_order():
    # An if block becomes straight-line code on temporaries and one if_else per name it assigns: a
    # statement reads the block's own earlier values, as Python does; only assignments to names (or
    # tuples of names) can be selected. Exact: the same arithmetic on floats.
    import ast

    import casadi as ca

    from workbench.elements import _Selectors
    with pytest.raises(TypeError, match="assignments to names only"):
        _Selectors().visit(ast.parse("def law(x):\n z = 0.0\n if x > 0:\n  x.a = 1\n return z\n"))
    source = ("def law(x):\n y = 0.0\n z = 1.0\n if x > 0:\n  y = 2.0 * x\n  z = y + 1.0\n  y += z\n"
              "  w, _ = x, 3.0\n else:\n  w = -x\n  if x < -1:\n   z = 5.0\n return y, z, w\n")
    plain, symbolic = {}, {"if_else": ca.if_else, "logic_and": ca.logic_and}
    exec(compile(source, "law", "exec"), plain)
    tree = ast.fix_missing_locations(_Selectors().visit(ast.parse(source)))
    exec(compile(tree, "law", "exec"), symbolic)
    for x in (2.0, 0.5, -0.5, -2.0):
        assert [float(v) for v in symbolic["law"](ca.DM(x))] == list(plain["law"](x))
