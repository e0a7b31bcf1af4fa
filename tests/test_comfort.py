"""ISO 2631-1 comfort: the Wk table and filter, the band and filter methods, the comfort scale."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import InputError
from workbench.comfort import (
    WK_BAND_CENTRES, WK_TABLE, band_rms, comfort_reaction, third_octave_bands, weighted_rms_bands,
    weighted_rms_filter, wk_filter, wk_response,
)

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
