"""ISO 8608 road: spectra, FFT synthesis against the direct sum, Parseval, PSD, coherence, delay."""

import dataclasses

from scipy.integrate import trapezoid

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from workbench import InputError, NyquistWarning
from workbench.profiles import draw_phases, harmonic_sum_direct, harmonic_sum_fft, road_profile
from workbench.road import ROAD_CLASSES, Road, coherence, spatial_psd, temporal_psd
from workbench.settings import TimeFidelity

WHEELBASE = 2.6


def test_class_levels_match_table_1(paper):
    levels = paper["road"]["class_Gd_n0_1e-6_m3"]
    for name, value in levels.items():
        assert_allclose(ROAD_CLASSES[name], value * 1e-6, rtol=1e-15)
    # ISO 8608: each class is 4× (6 dB... in displacement PSD, a factor 4) the one before.
    values = np.array(list(ROAD_CLASSES.values()))
    assert_allclose(values[1:] / values[:-1], 4.0, rtol=1e-15)


def test_spatial_and_temporal_psd():
    # Eq. 1 at n0 returns the class level; slope -2 in n.
    assert_allclose(spatial_psd(0.1, "C"), 256e-6, rtol=1e-15)
    assert_allclose(spatial_psd(0.2, "C") / spatial_psd(0.1, "C"), 0.25, rtol=1e-14)
    # Eq. 5 from Eqs. 2-3: G_d(f) = G_d(n)/v at n = f/v.
    v, f = 20.0, np.array([0.5, 2.0, 10.0])
    assert_allclose(temporal_psd(f, "C", v), spatial_psd(f / v, "C") / v, rtol=1e-15)
    # Variance is invariant under the change of variable: ∫G(n)dn = ∫G(f)df over matching bands.
    n = np.linspace(0.011, 2.83, 20001)
    assert_allclose(trapezoid(spatial_psd(n), n), trapezoid(temporal_psd(n * v, "C", v), n * v), rtol=1e-12)


def test_coherence_function():
    # Eq. 7: γ(0) = 1, γ = 1/2 where f/v = v_l.
    assert_allclose(coherence(0.0, 20.0), 1.0)
    assert_allclose(coherence(0.2 * 20.0, 20.0), 0.5, rtol=1e-15)


def test_paper_grid():
    road = Road()
    assert road.n_harmonics == 2820 and road.n_samples == 5001 and road.period_samples == 5000
    assert_allclose(road.frequencies[[0, -1]], [0.22, 56.6], rtol=1e-12)
    # The paper's rear delay (Eq. 9): 2.6 m at 20 m/s.
    assert_allclose(road.delay(WHEELBASE), 0.13, rtol=1e-14)


@pytest.mark.parametrize("derivative", [False, True])
def test_fft_synthesis_equals_direct_sum_with_aliasing(derivative):
    # The paper's grid aliases (56.6 Hz > 50 Hz). The FFT must reproduce the sampled direct sum,
    # aliasing included. 1e-12 m is the acceptance figure; float64 rounding of Σ 2820 terms of
    # ~1e-3 m with phase arguments up to 2π·56.6·50 ≈ 1.8e4 rad is ~1e-14 m.
    road = Road()
    amp, _ = road.amplitudes()
    phase = draw_phases(road, seed=7, realizations=[0])[0, 0]
    fft = harmonic_sum_fft(road, amp, phase, derivative=derivative)
    direct = harmonic_sum_direct(road.frequencies, amp, phase, road.time, derivative=derivative)
    scale = np.abs(direct).max()
    atol = 1e-12 if not derivative else 1e-12 * scale / 0.05  # velocity: same relative precision
    assert_allclose(fft, direct, rtol=0, atol=atol)


def test_road_profile_fft_equals_direct_for_all_four_wheels():
    road = Road(duration=5.0)  # shorter record: same grid, cheap direct sum
    a = road_profile(road, wheelbase=WHEELBASE, seed=3, realizations=[4], method="fft")
    b = road_profile(road, wheelbase=WHEELBASE, seed=3, realizations=[4], method="direct")
    assert_allclose(a.displacement, b.displacement, rtol=0, atol=1e-12)
    assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-10)


@pytest.mark.parametrize("speed", [20.0, 12.0])
def test_a_whole_period_fft_equals_direct_for_all_four_wheels(speed):
    # A whole period (1 000 samples + the closing one): at 20 m/s the rear wheels' delay is 13 whole
    # samples and the FFT synthesis shifts the front records; at 12 m/s (21.7 samples) it delays each
    # line's phase. Both are the direct sum to rounding (1e-12 of the ~0.03 m profile; the velocity's
    # 40 Hz lines make it ~250 times larger, with the same relative precision).
    road = Road(speed=speed, f_min=0.3, df=0.1, duration=10.0)
    assert road.period_samples == 1000 and road.n_samples == 1001
    a = road_profile(road, wheelbase=WHEELBASE, seed=3, realizations=[0, 5], method="fft")
    b = road_profile(road, wheelbase=WHEELBASE, seed=3, realizations=[0, 5], method="direct")
    assert_allclose(a.displacement, b.displacement, rtol=0, atol=1e-12)
    assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-12 * np.abs(b.velocity).max() / np.abs(b.displacement).max())


def test_variance_over_one_period_is_sum_of_psd_lines():
    # Sanity check (Eq. 8), without aliasing (f_max < Nyquist): over one period the variance of the
    # sampled sum is exactly Σ G(f_k) Δf, whatever the phases. 1e-10 relative is the acceptance figure.
    road = Road(f_max=49.98)
    p = road_profile(road, wheelbase=WHEELBASE, seed=11, realizations=3)
    N = road.period_samples
    var = p.displacement[..., :N].var(axis=-1)
    expected_right = np.sum(road.psd_right() * road.df)
    expected_left = np.sum(road.psd_left() * road.df)
    expected = np.array([expected_right, expected_left, expected_left, expected_right])
    assert_allclose(var, np.broadcast_to(expected, var.shape), rtol=1e-10)


def test_periodogram_of_one_period_is_the_target_psd():
    # Shinozuka's sum has deterministic amplitudes: the periodogram of one period equals G(f_k) at
    # every harmonic line and is zero between them, to rounding.
    road = Road(f_max=49.98)
    p = road_profile(road, wheelbase=WHEELBASE, seed=5, realizations=1)
    N, dt = road.period_samples, road.dt
    X = np.fft.rfft(p.displacement[0, :, :N], axis=-1)
    psd = 2.0 * np.abs(X) ** 2 * dt / N  # one-sided PSD, m² s
    lines = np.rint(road.frequencies / road.df).astype(int)
    assert_allclose(psd[0, lines], road.psd_right(), rtol=1e-9)
    assert_allclose(psd[1, lines], road.psd_left(), rtol=1e-9)
    others = np.setdiff1d(np.arange(psd.shape[-1]), lines)
    assert psd[:, others].max() < 1e-12 * psd.max()


def test_welch_psd_and_coherence_of_long_records():
    # A measured (Welch) PSD over many realizations must follow the target G_d(f) and γ G_d(f).
    road = Road(f_max=20.0, df=0.01, duration=100.0)
    p = road_profile(road, wheelbase=WHEELBASE, seed=2, realizations=8)
    from scipy.signal import csd, welch
    fs = 1 / road.dt
    f, Pr = welch(p.displacement[:, 0], fs=fs, nperseg=2000, axis=-1)
    _, Pl = welch(p.displacement[:, 1], fs=fs, nperseg=2000, axis=-1)
    band = (f > 1.0) & (f < 15.0)
    Pr, Pl = Pr.mean(0)[band], Pl.mean(0)[band]
    # 8 realizations × 19 half-overlapping segments: a relative standard error of about 1/sqrt(150) ≈ 8 %
    # per line; Hann leakage on a slope of f^-2 adds ~1 %. 25 % bounds each line at 3 sigma.
    assert_allclose(Pr, road.psd_right(f[band]), rtol=0.25)
    assert_allclose(Pl, road.psd_left(f[band]), rtol=0.25)
    # Averaged over the band the ratio left/right is γ(f) (Eq. 6): errors average out to ~1 %.
    assert_allclose(np.mean(Pl / Pr / coherence(f[band], road.speed)), 1.0, rtol=0.03)
    # Left and right tracks have independent phases: their measured coherence is small
    # (its expectation is ~1/n_averages ≈ 0.007 for independent signals).
    _, Sxy = csd(p.displacement[:, 0], p.displacement[:, 1], fs=fs, nperseg=2000, axis=-1)
    coh = np.abs(Sxy.mean(0)[band]) ** 2 / (Pr * Pl)
    assert coh.mean() < 0.05


def test_rear_wheels_see_the_front_track_delayed():
    road = Road(f_max=49.98)
    p = road_profile(road, wheelbase=WHEELBASE, seed=9, realizations=1)
    T = road.delay(WHEELBASE)
    lag = int(round(T / road.dt))  # 13 samples exactly on the paper's grid
    # z_dt(t) = z_d(t - T): the periodic record shifted by 13 samples.
    N = road.period_samples
    fr, rr = p.displacement[0, 0, :N], p.displacement[0, 3, :N]
    assert_allclose(rr, np.roll(fr, lag), rtol=0, atol=1e-13)
    fl, rl = p.displacement[0, 1, :N], p.displacement[0, 2, :N]
    assert_allclose(rl, np.roll(fl, lag), rtol=0, atol=1e-13)


def test_finite_difference_velocity_approaches_analytic():
    # Central differences are second order: error ~ (ω dt)²/6 at each harmonic. With the band cut at
    # 5 Hz and dt = 0.01 s, (2π·5·0.01)²/6 ≈ 1.6 % at the top line; the RMS error is a fraction of it.
    road = Road(f_max=5.0)
    a = road_profile(road, wheelbase=WHEELBASE, seed=1, realizations=1)
    b = road_profile(dataclasses.replace(road, velocity="difference"), wheelbase=WHEELBASE, seed=1, realizations=1)
    err = np.sqrt(np.mean((a.velocity - b.velocity)[..., 1:-1] ** 2)) / np.sqrt(np.mean(a.velocity ** 2))
    assert err < 0.016


def test_common_random_numbers():
    road = Road(duration=2.0)
    many = road_profile(road, wheelbase=WHEELBASE, seed=4, realizations=5)
    one = road_profile(road, wheelbase=WHEELBASE, seed=4, realizations=[3])
    # Realization 3 does not depend on how many are drawn.
    assert_allclose(many.displacement[3], one.displacement[0], rtol=0, atol=0)
    other = road_profile(road, wheelbase=WHEELBASE, seed=5, realizations=[3])
    assert not np.allclose(other.displacement, one.displacement)
    # A batch's records are folded on all threads and transformed on all CPUs: the same bits as alone.
    for speed in (20.0, 12.0):  # the rear tracks shifted, or delayed line by line
        threaded = road_profile(Road(speed=speed), wheelbase=WHEELBASE, seed=4, realizations=9)
        for r in (0, 8):
            alone = road_profile(Road(speed=speed), wheelbase=WHEELBASE, seed=4, realizations=[r])
            assert_array_equal(threaded.displacement[r], alone.displacement[0])
            assert_array_equal(threaded.velocity[r], alone.velocity[0])


def test_nyquist_warning_once_per_grid_and_true_to_it(monkeypatch):
    import warnings

    import workbench.road
    monkeypatch.setattr(workbench.road, "_WARNED_GRIDS", set())  # a fresh process
    with pytest.warns(NyquistWarning, match="56.6 Hz exceed the Nyquist frequency 50 Hz.*the paper's setting"):
        road_profile(Road(duration=1.0), wheelbase=WHEELBASE, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NyquistWarning)
        road_profile(Road(duration=1.0), wheelbase=WHEELBASE, seed=1)  # the same grid: said once
        road_profile(Road(duration=1.0, f_max=40.0), wheelbase=WHEELBASE, seed=0)  # below Nyquist: nothing
    with pytest.warns(NyquistWarning) as record:
        road_profile(Road(duration=1.0, dt=0.02), wheelbase=WHEELBASE, seed=0)  # another grid: not the paper's
    assert "paper" not in str(record[0].message)


@pytest.mark.parametrize("kwargs, parameter", [
    ({"road_class": "Z"}, "road_class"),
    ({"speed": 0.0}, "road.speed"),
    ({"speed": -20.0}, "road.speed"),
    ({"dt": 0.0}, "road.dt"),
    ({"dt": float("nan")}, "road.dt"),
    ({"duration": 0.001}, "road.duration"),
    ({"f_max": 0.1}, "road.f_max"),
    ({"df": -0.02}, "road.df"),
    ({"velocity": "spline"}, "road.velocity"),
])
def test_bad_road_input(kwargs, parameter):
    with pytest.raises(InputError) as err:
        Road(**kwargs)
    assert err.value.parameter == parameter


def test_direct_sum_on_a_non_commensurate_grid():
    road = Road(f_min=0.215, duration=2.0)
    assert road.period_samples is None
    p = road_profile(road, wheelbase=WHEELBASE, seed=0)  # 'auto' falls back to the direct sum
    assert p.displacement.shape == (1, 4, 201)
    with pytest.raises(InputError, match="FFT"):
        road_profile(road, wheelbase=WHEELBASE, seed=0, method="fft")


# IRI: the Golden Car by simulation and in closed form (issue 17, part 3).

def test_iri_of_a_sinusoid_is_the_golden_cars_gain():
    from workbench.iri import BASE, SPEED, golden_car_response, profile_iri
    x = np.arange(0.0, 400.0 + 0.0125, 0.025)
    for n, A in ((0.1, 0.01), (0.5, 0.002)):
        y = A * np.sin(2 * np.pi * n * x)
        # mean |Δż| of a sinusoid is (2/π) × its amplitude |H| |sinc(n b)| A; the 250 mm average of a
        # sampled sinusoid is sinc(n b) to 1e-4 at 10 samples per base
        expected = 1000 * (2 / np.pi) * abs(golden_car_response(n)) * abs(np.sinc(n * BASE)) * A / SPEED
        # 1 %: the 11 m start-up transient (time constant 1/c = 0.17 s, 3.7 m) over 400 m, and the
        # non-whole number of periods of |Δż|
        assert profile_iri(x, y) == pytest.approx(expected, rel=1e-2)


def test_iri_simulated_over_generated_profiles_matches_the_closed_form():
    from workbench.iri import profile_iri
    from workbench.road import iri_from_psd
    from workbench.roadsummary import generated_profile
    road = Road(road_class="D")
    runs = [profile_iri(*generated_profile(road, length=1000.0, seed=s)) for s in (1, 2, 3)]
    closed = iri_from_psd(road.level)
    # 3 %: each 1 km profile's IRI scatters by about 1 % around the Gaussian expectation (its
    # |Δż| is a time average), and E|x| = σ √(2/π) holds for the Gaussian sum of 2 820 harmonics
    assert np.mean(runs) == pytest.approx(closed, rel=3e-2)
    assert iri_from_psd(4 * road.level) == pytest.approx(2 * closed, rel=1e-12)  # IRI ∝ √G_d(n0)


def test_an_iri_stands_for_its_roughness_and_class():
    from workbench.road import iri_from_psd, roughness_for_iri
    level = roughness_for_iri(2.5)
    assert iri_from_psd(level) == pytest.approx(2.5, rel=1e-12)
    road = Road(roughness=level)
    assert road.road_class == "A" and road.level == level and road.label.startswith("G_d(n0)")
    assert Road(roughness=300e-6).road_class == "C" and Road(roughness=600e-6).road_class == "D"
    with pytest.raises(InputError, match="iri"):
        roughness_for_iri(500.0)
    # Road.from_iri: the road of that roughness, and both of the IRI's rules, which the CLI and the study use
    assert Road.from_iri(2.5, speed=25.0) == Road(roughness=level, speed=25.0)
    with pytest.raises(InputError, match="no value with a road class"):
        Road.from_iri(2.5, road_class="C")
    for bad in (0.0, -1.0, 100.5, float("nan")):
        with pytest.raises(InputError, match="iri"):
            Road.from_iri(bad)


def test_measured_profiles_are_read_as_data_and_drive_the_car(tmp_path):
    from workbench.evaluation import evaluate_profile
    from workbench.profiles import profile_inputs, read_profile_csv
    from workbench.vehicle import Design, Vehicle
    path = tmp_path / "flat.csv"
    path.write_text("distance_m,elevation_m\n" + "".join(f"{0.1 * i:.1f},0.05\n" for i in range(2000)))
    x, y = read_profile_csv(path)
    profile = profile_inputs(x, y, speed=20.0, dt=0.01, wheelbase=Vehicle().wheelbase)
    ev = evaluate_profile(Design(), profile, dt=0.01, speed=20.0)
    # a level profile is a rigid offset: nothing moves (exactly, from rest)
    assert ev.objectives().tolist() == [[0.0, 0.0, 0.0]] and ev.to_dict()["road"]["profile"] == "profile"
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,0\n1,2\n")
    with pytest.raises(InputError, match="line 3"):
        read_profile_csv(bad)
    bad.write_text("0,0\n1,x\n")
    with pytest.raises(InputError, match="line 2"):
        read_profile_csv(bad)


# Road events (issue 17, part 2).

def test_event_shapes_and_the_rear_axles_delay():
    from workbench.profiles import road_profile
    from workbench.road import RoadEvent, parse_event
    bump = RoadEvent("bump", at=10.0, height=0.05, length=0.8)
    s = np.linspace(9.0, 12.0, 30001)
    y, dy = bump.elevation(s)
    assert y.max() == pytest.approx(0.05, rel=1e-6) and y[0] == y[-1] == 0.0
    # up and down again; the slope jumps by hπ/L = 0.196 at both ends, where the trapezoid rule on
    # a 1e-4 m grid errs by about 0.196 × 1e-4
    assert trapezoid(dy, s) == pytest.approx(0.0, abs=4e-5)
    assert trapezoid(y, s) == pytest.approx(2 * 0.05 * 0.8 / np.pi, rel=1e-6)  # ∫ h sin(πs/L) = 2hL/π
    hump = parse_event("hump:height=0.075,length=3.7,at=20")
    assert hump.ramp == pytest.approx(3.7 / 3) and hump.elevation(np.array([21.85]))[0][0] == pytest.approx(0.075)
    pothole = parse_event("pothole:depth=0.08,length=0.6,at=5,track=left")
    assert pothole.elevation(np.array([5.3]))[0][0] == pytest.approx(-0.08)
    road = Road(duration=5.0, events=(hump, pothole), random=False)
    p = road_profile(road, wheelbase=2.6, seed=0)
    lag = int(round(2.6 / (road.speed * road.dt)))  # 13 samples: the rear meets it a wheelbase later
    assert_allclose(p.displacement[0, 3, lag:], p.displacement[0, 0, :-lag], atol=1e-15)  # RR after FR
    assert p.displacement[0, 1].min() == pytest.approx(-0.08) and p.displacement[0, 0].min() == 0.0  # left only
    with pytest.raises(InputError, match="hump.length"):
        parse_event("hump:height=0.075,at=20")
    with pytest.raises(InputError, match="ramp"):
        parse_event("cleat:height=0.02,length=0.02,at=1,ramp=0.02")


def test_events_superpose_on_the_random_road_and_need_the_time_domain():
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    from workbench.nonlinear import simulate_nonlinear
    from workbench.road import parse_event
    from workbench.timedomain import simulate
    from workbench.vehicle import Design, Vehicle
    hump = parse_event("hump:height=0.075,length=3.7,at=20,track=right")
    both = simulate(Design(), road=Road(events=(hump,)), seed=2, realizations=2)
    alone = simulate(Design(), road=Road(events=(hump,), random=False), seed=2, realizations=2)
    rand = simulate(Design(), road=Road(), seed=2, realizations=2)
    # the linear car: the periodic random response plus the event's response from rest, to rounding
    assert_allclose(both.zddot, rand.zddot + alone.zddot, rtol=0, atol=1e-12 * np.abs(both.zddot).max())
    stepped, _ = simulate_nonlinear(Design(), road=Road(events=(hump,)), seed=2, realizations=2)
    assert_allclose(stepped.zddot, both.zddot, rtol=0, atol=1e-12 * np.abs(both.zddot).max())  # a second method
    with pytest.raises(InputError, match="events"):
        frequency_evaluate(Design(), road=Road(events=(hump,)))
    with pytest.raises(InputError, match="events"):
        evaluate(Design(), road=Road(events=(hump,)), fidelity=TimeFidelity(realizations=2, engine="periodic"))
    pothole = parse_event("pothole:depth=0.08,length=0.6,at=30")
    ev = evaluate(Design(), road=Road(events=(pothole,), random=False, duration=5.0),
                  fidelity=TimeFidelity(realizations=1), vehicle=Vehicle(tyre_contact="unilateral"), comfort=True)
    # an 8 cm pothole at 20 m/s throws every wheel off the road (bilateral tyres would pull)
    assert (ev.contacts.lift_offs[0, 0] >= 1).all() and (ev.contacts.airborne_fraction[0, 0] > 0).all()
    peaks = ev.to_dict()["peaks"]
    records, _ = simulate_nonlinear(Design(), road=Road(events=(pothole,), random=False, duration=5.0),
                                    vehicle=Vehicle(tyre_contact="unilateral"))
    assert peaks["seat_acceleration"]["max"] == pytest.approx(np.abs(records.seat_acceleration).max(), rel=1e-12)
    assert peaks["tyre_force"]["max"]["FR"] == pytest.approx(np.abs(records.wheel_load[0, 0, 0]).max(), rel=1e-12)


def test_the_roads_rules_name_what_they_refuse():
    # Each rule lives on Road; the engines and the study call it with their purpose.
    from workbench.road import RoadEvent
    bumpy = Road(duration=5.0, events=(RoadEvent("bump", at=10.0, height=0.05, length=0.5),))
    with pytest.raises(InputError, match=r"road.events = .* none in the frequency domain \(a discrete obstacle"):
        bumpy.require_stationary("in the frequency domain")
    assert Road().require_stationary("anywhere") == Road()
    with pytest.raises(InputError, match=r"road.velocity = 'difference' .* 'analytic' for a frequency-domain"):
        Road(velocity="difference").require_analytic_velocity()
    assert Road().require_period("initial", "periodic", "'rest'") == 5000  # 1 / (0.02 Hz × 0.01 s)
    with pytest.raises(InputError, match=r"initial = 'periodic' .* 'rest' on a road grid that is not periodic"):
        Road(df=0.03).require_period("initial", "periodic", "'rest'")


def test_a_two_track_profile_with_identical_tracks_is_the_one_column_file_bit_for_bit(tmp_path, capsys):
    """Issue 37, item 3: distance, left, right. Identical columns are the one-line profile exactly (each
    track's inputs the same interpolation of the same numbers); the CLI prints the same JSON objectives."""
    import json

    from workbench.cli import main
    from workbench.profiles import profile_inputs, read_profile_csv
    x = np.arange(0.0, 300.0, 0.05)
    y = 0.01 * np.sin(2 * np.pi * x / 7.3) + 0.004 * np.sin(2 * np.pi * x / 1.9)
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    one.write_text("distance,elevation\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(x.tolist(), y.tolist())))
    two.write_text("distance,left,right\n" + "".join(f"{a!r},{b!r},{b!r}\n" for a, b in zip(x.tolist(), y.tolist())))
    p1 = profile_inputs(*read_profile_csv(one), speed=15.0, dt=0.01, wheelbase=2.6)
    p2 = profile_inputs(*read_profile_csv(two), speed=15.0, dt=0.01, wheelbase=2.6)
    assert np.array_equal(p1.displacement, p2.displacement) and np.array_equal(p1.velocity, p2.velocity)
    outs = []
    for path in (one, two):
        assert main(["evaluate", "--profile", str(path), "--speed", "15", "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    assert outs[0]["objectives"] == outs[1]["objectives"] and outs[0]["rms"] == outs[1]["rms"]


def test_swapped_tracks_mirror_roll_and_the_corners_of_a_symmetric_car(tmp_path):
    """On a car symmetric left to right (b_l = b_r, the seat 1 nm off the centre line: the model takes b_s > 0),
    the left and right tracks swapped give the same heave, pitch and roll RMS and each corner's figures on the
    other side (to 1e-7: the seat's 1 nm against the 0.75 m
    half-track, and the rounding of the same operations in another order)."""
    from workbench.evaluation import evaluate_profile
    from workbench.profiles import profile_inputs, read_profile_csv
    from workbench.vehicle import Design, Vehicle
    x = np.arange(0.0, 200.0, 0.05)
    left, right = 0.01 * np.sin(2 * np.pi * x / 6.1), 0.006 * np.sin(2 * np.pi * x / 2.3 + 0.4)
    car = Vehicle(b_l=0.75, b_r=0.75, b_s=1e-9)
    runs = []
    for a, b in ((left, right), (right, left)):
        path = tmp_path / "track.csv"
        path.write_text("".join(f"{u!r},{v!r},{w!r}\n" for u, v, w in zip(x.tolist(), a.tolist(), b.tolist())))
        profile = profile_inputs(*read_profile_csv(path), speed=20.0, dt=0.01, wheelbase=car.wheelbase)
        runs.append(evaluate_profile(Design(), profile, dt=0.01, speed=20.0, vehicle=car))
    z, zs = runs[0].mean("rms_z")[0], runs[1].mean("rms_z")[0]
    np.testing.assert_allclose(zs, z[[0, 1, 2, 3, 5, 4, 7, 6]], rtol=1e-7, atol=0)  # FR <-> FL, RL <-> RR
    stroke, swapped = runs[0].mean("rms_stroke")[0], runs[1].mean("rms_stroke")[0]
    np.testing.assert_allclose(swapped, stroke[[1, 0, 3, 2]], rtol=1e-7, atol=0)
    assert z[3] > 1e-4  # the tracks differ: the body rolls


def test_a_rig_replay_of_rig_out_is_the_road_evaluation_of_that_seed(tmp_path, capsys):
    """Issue 37, item 4: the four wheel inputs of realization 0 of seed 7 written by 'road --rig-out' and
    replayed by 'evaluate --rig' give the road evaluation of seed 7 from rest (the road's velocity by the same
    differences) to 1e-9: the samples are the engine's own, only the engines differ (the recurrence against
    the compiled stepper), and their rounding is about 1e-12."""
    import dataclasses
    import json

    from workbench.cli import main
    from workbench.evaluation import evaluate
    from workbench.settings import TimeFidelity
    from workbench.vehicle import Design
    rig = tmp_path / "rig.csv"
    assert main(["road", "--rig-out", str(rig), "--seed", "7", "--rig-duration", "20"]) == 0
    capsys.readouterr()
    assert main(["evaluate", "--rig", str(rig), "--json"]) == 0
    replay = json.loads(capsys.readouterr().out)
    road = dataclasses.replace(Road.at_speed("C", 20.0, base=Road()), duration=20.0, dt=0.01, velocity="difference")
    ev = evaluate(Design(), road=road, fidelity=TimeFidelity(realizations=1, seed=7, initial="rest"))
    np.testing.assert_allclose([replay["objectives"][k]["mean"] for k in ("F1", "F2", "F3")], ev.objectives()[0],
                               rtol=1e-9, atol=0)
    assert replay["road"]["profile"] == f"rig {rig}"


def test_a_rig_file_off_the_grid_is_interpolated_and_a_bad_one_named_by_line(tmp_path):
    from workbench.profiles import read_rig_csv, rig_inputs
    t = np.arange(0.0, 2.0 + 1e-9, 0.005)  # 200 Hz, onto the 100 Hz grid: every other sample, exactly
    z = np.stack([np.sin(t), np.cos(t), t, -t])
    fine = rig_inputs(t, z, dt=0.01)
    np.testing.assert_allclose(fine.displacement[0], z[:, ::2], rtol=0, atol=1e-15)  # interpolation at the knots
    np.testing.assert_array_equal(fine.time, 0.01 * np.arange(201))
    path = tmp_path / "rig.csv"
    for text, line, words in (("time,FR,FL,RL,RR\n0,0,0,0,0\n0.01,0,0,0\n", "line 3", "five finite numbers"),
                              ("0,0,0,0,0\n0.01,0,0,0,0\n0.01,0,0,0,0\n", "line 3", "a time after the previous"),
                              ("0,0,0,0,0\n0.01,0,0,nan,0\n", "line 2", "five finite numbers")):
        path.write_text(text)
        with pytest.raises(InputError, match=line + ".*" + words):
            read_rig_csv(path)
    path.write_text("0,0,0,0,0\n0.01,0,0,0,0\n")
    with pytest.raises(InputError, match="at least 3 samples"):
        read_rig_csv(path)
