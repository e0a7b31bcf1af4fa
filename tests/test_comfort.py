"""ISO 2631-1 comfort: the Wk table and filter, the band and filter methods, the comfort scale, VDV, MTVV,
crest factor, We and the total value, and the health guidance."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import InputError
from workbench.comfort import (
    A8_ACTION, A8_LIMIT, K_FACTORS, WK_BAND_CENTRES, WK_TABLE, ComfortMetrics, assessment, band_rms, comfort_reaction,
    crest_factor, daily_exposure, exposure_vdv, mtvv, record_rms, third_octave_bands, total_value,
    vibration_dose_value, weighted_rms_bands, weighted_rms_filter, weighting_response, wk_filter, wk_response,
)
from workbench.settings import TimeFidelity
from workbench.vehicle import Design

DT = 0.01
T = np.arange(5001) * DT


def test_wk_table_is_the_standard(paper):
    wk = paper["iso2631_Wk"]
    assert_allclose(WK_BAND_CENTRES, wk["band_centre_hz"], rtol=0)
    assert_allclose(WK_TABLE * 1000, wk["factor_x1000"], rtol=0)


def test_analytic_filter_matches_table_within_2_percent():
    # ISO 2631-1 Table 3 is the analytic filter rounded to three significant digits and evaluated at
    # the exact base-10 centres; the standard's table prints 3 digits and the acceptance allows 2 %.
    centre, _, _ = third_octave_bands()
    assert_allclose(np.abs(wk_response(centre)), WK_TABLE, rtol=0.02)


def test_band_edges_tile_the_axis():
    centre, lo, hi = third_octave_bands()
    assert_allclose(lo[1:], hi[:-1], rtol=1e-15)
    assert_allclose(np.sqrt(lo * hi), centre, rtol=1e-14)
    assert_allclose(centre[[0, 20, 29]], [0.1, 10.0, 79.43282347], rtol=1e-8)


@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 4.0, 8.0, 16.0])
def test_band_method_on_a_tone(f):
    # A sine of amplitude A at a band centre: band RMS A/√2 in that band, so a_w = W_i A/√2.
    # The record is 50 s (5001 samples): the tone sits within 1e-4 of a Fourier line, leakage outside
    # the band is < 0.2 % of the power.
    x = 3.0 * np.sin(2 * np.pi * f * T)
    centre, a = band_rms(x, DT)
    i = np.argmin(np.abs(WK_BAND_CENTRES - f))
    assert_allclose(a[i], 3.0 / np.sqrt(2), rtol=2e-3)
    assert_allclose(weighted_rms_bands(x, DT), WK_TABLE[i] * 3.0 / np.sqrt(2), rtol=2e-3)


def test_band_rms_obeys_parseval_inside_the_bands():
    # Power of a broadband signal within 0.089-89 Hz: Σ a_i² equals the mean square of the record
    # minus the DC line (no line of a 100 Hz record lies above 50 Hz); exact to rounding.
    rng = np.random.default_rng(0)
    x = rng.standard_normal(5001)
    _, a = band_rms(x, DT)
    X = np.fft.rfft(x)
    lowest_edge = third_octave_bands()[1][0]
    below = np.fft.rfftfreq(x.size, DT) < lowest_edge
    power = np.abs(X) ** 2 / x.size ** 2
    power[1:(x.size + 1) // 2] *= 2
    assert_allclose((a ** 2).sum(), power[~below].sum(), rtol=1e-12)
    assert_allclose(power.sum(), np.mean(x ** 2), rtol=1e-12)


@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 5.0, 10.0, 16.0, 25.0])
def test_time_domain_filter_method_on_a_tone(f):
    # The filter method, run at 800 Hz after polyphase interpolation, against the analytic |Wk(f)|:
    # first-order hold at 800 Hz attenuates by sinc²(f/800) (0.1 % at 16 Hz, 0.3 % at 25 Hz) and the
    # interpolation filter's passband ripple is of the same order; 0.6 % bounds both.
    x = np.sin(2 * np.pi * f * T)
    assert_allclose(weighted_rms_filter(x, DT), np.abs(wk_response(f)) / np.sqrt(2), rtol=6e-3)


def test_filter_phase_matches_the_analytic_response():
    f = 4.0
    y = wk_filter(np.sin(2 * np.pi * f * T), DT)
    H = wk_response(f)
    expected = np.abs(H) * np.sin(2 * np.pi * f * T + np.angle(H))
    # Periodic start: no transient; amplitude and phase errors of 0.1 % (see the tone test).
    assert_allclose(y, expected, rtol=0, atol=3e-3 * np.abs(H))


def test_band_and_filter_methods_agree_on_the_seat_acceleration_of_x_R(xr_evaluation):
    from workbench.timedomain import simulate
    r = simulate(xr_evaluation.designs, seed=1, realizations=10)
    a = r.seat_acceleration[0]
    band, filt = weighted_rms_bands(a, DT), weighted_rms_filter(a, DT)
    # The acceptance figure: 2 %. The methods differ by construction (table factors vs the analytic
    # curve, ≤ 1.8 % at any band; band-edge versus smooth weighting); on x_R they differ by ~0.3 %.
    assert_allclose(filt, band, rtol=0.02)


@pytest.mark.parametrize("a, label", [
    (0.2, "not uncomfortable"),
    (0.4, "a little uncomfortable"),
    (0.55, "a little uncomfortable / fairly uncomfortable"),
    (0.9, "fairly uncomfortable / uncomfortable"),
    (1.4, "uncomfortable / very uncomfortable"),
    (2.2, "very uncomfortable / extremely uncomfortable"),
    (3.0, "extremely uncomfortable"),
])
def test_comfort_scale(a, label):
    # ISO 2631-1 Annex C (paper Table 3); its ranges overlap on purpose.
    assert comfort_reaction(a) == label


def test_comfort_scale_rejects_bad_values():
    for bad in (-0.1, float("nan")):
        with pytest.raises(InputError):
            comfort_reaction(bad)


# ISO 2631-1 beyond the weighted RMS: closed forms of a sinusoid, the standard's formulas.


def test_a_sinusoids_vdv_mtvv_and_crest_factor_are_their_closed_forms():
    A, T = 1.3, 50.0
    t = np.arange(0.0, T + DT / 2, DT)
    x = A * np.sin(2 * np.pi * 2.5 * t)  # 125 whole periods, the peaks on samples
    # Over whole periods the trapezoid sums of sin² and sin⁴ are exact (discrete orthogonality,
    # 40 samples a period): rounding only.
    assert_allclose(record_rms(x, DT), A / np.sqrt(2), rtol=1e-12)
    assert_allclose(vibration_dose_value(x, DT), A * (3 * T / 8) ** 0.25, rtol=1e-12)  # ∫ sin⁴ = 3T/8
    assert_allclose(crest_factor(x, DT), np.sqrt(2), rtol=1e-12)
    y = A * np.sin(2 * np.pi * 2.0 * t)  # 2 whole periods in every 1 s window
    assert_allclose(mtvv(y, DT), A / np.sqrt(2), rtol=1e-12)
    burst = y * (np.abs(t - 20.0) < 0.5)  # one second of the sinusoid in silence: MTVV/a_w = √T
    assert_allclose(mtvv(burst, DT) / record_rms(burst, DT), np.sqrt(T), rtol=2e-2)  # the burst's 1 s ± a sample
    with pytest.raises(InputError, match="signal length"):
        mtvv(y[:50], DT)  # half a second cannot hold a 1 s window


def test_weighted_vdv_of_a_sinusoid_follows_the_filter_gain():
    f, A = 8.0, 2.0
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    aw = wk_filter(A * np.sin(2 * np.pi * f * t), DT)
    gain = np.abs(wk_response(f))
    # 6e-3: the filter method's discretisation at this rate (test_filter_method above)
    assert_allclose(vibration_dose_value(aw, DT), gain * A * (3 * 10.0 / 8) ** 0.25, rtol=6e-3)
    assert_allclose(crest_factor(aw, DT), np.sqrt(2), rtol=6e-3)


def test_we_is_a_velocity_weighting_above_one_hertz():
    # ISO 2631-1 Table A.2: We has f3 = f4 = 1 Hz and no upward step, so above a few hertz its
    # gain falls as f4²/(f3 f) = 1/f (f in Hz); at 10 Hz the exact transition term is
    # |1 + 10j| / |1 − 100 + 10j/0.63| = 0.1002 and the band limits cost 5e-5.
    assert_allclose(10.0 * np.abs(weighting_response(10.0, "We")), 1.002, rtol=1e-3)
    f = np.array([12.5, 16.0, 20.0, 25.0])
    assert_allclose(f * np.abs(weighting_response(f, "We")), 1.0, rtol=5e-3)  # 1/f within the Q4 term
    with pytest.raises(InputError, match="weighting"):
        weighting_response(1.0, "Wz")


def test_total_value_and_health_guidance_are_the_formulas():
    assert_allclose(total_value(1.0, 1.0, 1.0), np.sqrt(1 + 0.63 ** 2 + 0.40 ** 2), rtol=1e-15)
    assert K_FACTORS == {"vertical": 1.0, "roll": 0.63, "pitch": 0.40}  # ISO 2631-1 8.2.3, seat surface
    assert_allclose(daily_exposure(0.6, 2.0), 0.3, rtol=1e-15)  # A(8) = a_w (T/8 h)^(1/2)
    assert_allclose(exposure_vdv(2.0, 50.0, 8.0), 2.0 * (8 * 3600 / 50.0) ** 0.25, rtol=1e-15)
    quiet = assessment(0.4, 0.4, 1.0, 0.5, 3.0, 50.0, 8.0)
    assert quiet["basic_method_sufficient"] and "below the action value 0.5" in quiet["health"]
    loud = assessment(1.2, 1.3, 5.0, 1.5, 3.0, 50.0, 8.0)
    assert f"above the limit value {A8_LIMIT:g}" in loud["health"] and A8_ACTION == 0.5
    shock = assessment(0.4, 0.4, 1.0, 0.5, 9.5, 50.0, 8.0)  # crest factor above 9
    assert not shock["basic_method_sufficient"] and "shocks" in shock["method"]


def test_time_domain_iso_quantities_match_the_frequency_domain():
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    from workbench.road import Road
    from workbench.vehicle import Design
    road = Road(duration=50.0)
    ev = evaluate(Design(), road=road, fidelity=TimeFidelity(realizations=16, seed=3), comfort=True)
    fe = frequency_evaluate(Design(), road=road)
    for key in ("a_w", "a_roll", "a_pitch", "a_v"):
        # 2 %: the 16-realization mean's 95 % interval is about ±1.2 % (compare), plus the filter
        # method's discretisation (< 0.2 % at 800 Hz)
        assert_allclose(getattr(ev.comfort, key).mean(), getattr(fe.comfort, key)[0, 0], rtol=2e-2)
    # 5 %: Davenport's expected peak is an asymptotic estimate; sampling at 100 Hz also misses the
    # true peak by up to 1 − cos(π f dt) (0.2 % at 2 Hz)
    assert_allclose(ev.comfort.peak.mean(), fe.comfort.peak[0, 0], rtol=5e-2)
    data = ev.to_dict()["comfort"]
    assert set(data) >= {"a_w", "vdv", "mtvv", "crest_factor", "a_v", "peak", "verdicts"}
    assert data["vdv"]["mean"] == pytest.approx(ev.comfort.vdv.mean(), rel=1e-12)


def test_comfort_metrics_from_records_take_the_seat_and_the_rotations():
    t = np.arange(0.0, 20.0 + DT / 2, DT)
    seat = np.sin(2 * np.pi * 4.0 * t)[None]
    zero = np.zeros_like(seat)
    m = ComfortMetrics.from_records(seat, zero, zero, DT, periodic=True)
    # 6e-3: the filter method's discretisation (test_filter_method above)
    assert_allclose(m.a_w, np.abs(wk_response(4.0)) / np.sqrt(2), rtol=6e-3)
    assert_allclose(m.a_v, m.a_w, rtol=1e-15)
    assert m.duration == pytest.approx(20.0)


def test_periodic_records_are_weighted_exactly_line_by_line():
    from workbench.comfort import weighted_periodic
    t = np.arange(0.0, 10.0 + DT / 2, DT)  # 10 s: 0.1 Hz lines, the closing sample included
    freqs, amps = (0.5, 4.0, 12.3), (0.3, 1.0, 0.2)
    x = sum(a * np.sin(2 * np.pi * f * t) for f, a in zip(freqs, amps))
    got = weighted_periodic(x, DT)
    H = wk_response(np.array(freqs))
    exact = sum(a * np.abs(h) * np.sin(2 * np.pi * f * t + np.angle(h)) for f, a, h in zip(freqs, amps, H))
    assert_allclose(got, exact, rtol=0, atol=1e-12)  # the analog filter's steady state, to rounding
    # the time-domain filter method approaches it (its discretisation, test_filter_method above: 6e-3)
    assert_allclose(record_rms(wk_filter(x, DT), DT), record_rms(exact, DT), rtol=6e-3)
    we = weighted_periodic(x, DT, "We")
    assert_allclose(record_rms(we, DT), np.sqrt(sum((a * abs(weighting_response(f, "We"))) ** 2 / 2
                                                    for f, a in zip(freqs, amps))), rtol=1e-12)


# Absorbed power (issue 37, item 6; ../shared/spec/absorbed_power.md, values in docs/method.md) ------------

def test_absorbed_powers_gain_is_the_specs_table():
    """K(f) = 10.7639 |H(j 2π f)|² at the spec's four frequencies, given there to 4-5 significant digits
    (rtol 1e-4: their rounding is at most 6e-5 relative)."""
    from workbench.comfort import absorbed_power_gain
    assert_allclose(absorbed_power_gain(np.array([1.0, 4.46, 5.0, 20.0])), [0.08346, 2.2427, 2.1090, 0.13623],
                    rtol=1e-4, atol=0)


def test_a_5_hz_sinusoid_absorbs_2_109_w_in_both_methods_and_by_chronos_own_filter():
    """1 m/s² RMS at 5 Hz: K(5) = 2.1090 W (the frequency domain's line); the time domain's periodic record
    (60 s at 100 Hz, weighted line by line) the same to 1e-9 (a DFT of whole periods); Chrono's discrete filter,
    the bilinear transform at 1 kHz from rest (scipy.signal.bilinear, an independent path), 2.1088 W after
    its transient as the spec says (1e-4: the bilinear transform's warping at 5 Hz and 1 kHz is 3e-5); the
    workbench's filter method from rest at 100 Hz within its interpolation's 0.25 % (resample_poly's
    passband ripple at 5 Hz, the same in a_w², measured 0.22 %)."""
    import scipy.signal
    from workbench.comfort import ABSORBED_POWER_FILTER as A, FOOT, absorbed_power_gain
    assert_allclose(absorbed_power_gain(np.array([5.0]))[0], 2.1090, rtol=1e-4)
    dt = 0.01
    t = np.arange(0.0, 60.0 + dt / 2, dt)
    seat = np.sqrt(2.0) * np.sin(2 * np.pi * 5.0 * t)
    zero = np.zeros_like(seat)
    periodic = ComfortMetrics.from_records(seat[None], zero[None], zero[None], dt, periodic=True)
    assert_allclose(periodic.absorbed_power[0], absorbed_power_gain(np.array([5.0]))[0], rtol=1e-9)
    rest = ComfortMetrics.from_records(seat[None], zero[None], zero[None], dt, periodic=False)
    assert_allclose(rest.absorbed_power[0], 2.1090, rtol=2.5e-3)
    fine = np.arange(0.0, 60.0, 1e-3)
    b, a = scipy.signal.bilinear(A["gain"] * np.polymul([1, A["zero"], 0], 1),
                                 np.polymul([1, A["pole"]], [1, A["s1"], A["s0"]]), fs=1000.0)
    y = scipy.signal.lfilter(b, a, np.sqrt(2.0) * np.sin(2 * np.pi * 5.0 * fine) / FOOT)
    assert_allclose(np.mean(y[5000:] ** 2), 2.1088, rtol=1e-4)


def test_absorbed_power_agrees_between_the_methods_for_x_r():
    """x_R on class C at 20 m/s: the time domain's mean over 50 realizations against the frequency domain's
    ∫ K S_a df, within 4 standard errors + 1 % (the spec's acceptance: the 1 % for the Newmark grid's aliasing
    above 50 Hz, where K is 0.06 of its peak)."""
    from workbench.evaluation import evaluate
    ev = evaluate(Design(), fidelity=TimeFidelity(realizations=50, seed=11), comfort=True)
    fe = evaluate(Design(), method="frequency")
    p = ev.comfort.absorbed_power[0]
    se = p.std(ddof=1) / np.sqrt(p.size)
    assert abs(p.mean() - fe.comfort.absorbed_power[0, 0]) <= 4 * se + 0.01 * fe.comfort.absorbed_power[0, 0]
    assert 0.2 < fe.comfort.absorbed_power[0, 0] < 0.6  # x_R absorbs about 0.36 W: far below the 6 W criterion


def test_absorbed_power_is_a_constraint_and_reported(tmp_path, capsys):
    from studyfiles import small_study_text
    from workbench.cli import main
    from workbench.study import load_study
    path = tmp_path / "ap.toml"
    path.write_text(small_study_text("ap", method="frequency", generations=2) + '[constraints]\nabsorbed_power = "<= 0.3"\n')
    assert load_study(path).constraints[0].quantity == "absorbed_power"
    assert main(["optimize", str(path), "--out", str(tmp_path / "o"), "--json", "--no-progress", "--no-figures"]) == 0
    summary = json.loads(capsys.readouterr().out)
    values = [p["constraints"]["absorbed_power"] for p in summary["front"]]
    assert all(0.0 < v < 6.0 for v in values)
    assert [p["feasible"] for p in summary["front"]] == [v <= 0.3 for v in values]
    assert "absorbed power at the seat (W" in (tmp_path / "o" / "report.md").read_text()
