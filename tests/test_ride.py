"""Primary and secondary ride bands (workbench.ride): exact sums, sinusoids of known power, the
time domain against the frequency domain, every engine, and refused edges."""

import json
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.errors import InputError
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.ride import RIDE_SIGNALS, RideBands, RideMetrics
from workbench.road import Road
from workbench.vehicle import Design, Vehicle
from workbench.settings import TimeFidelity

SOFT = Design(k_seat=9000.0, c_seat=120.0, k_front=12000.0, c_front=1800.0, k_rear=15000.0, c_rear=2000.0)


def test_sinusoids_of_known_power_fall_in_their_bands():
    """Sinusoids on the record's bins: each band's mean square is the sum of its A²/2, exactly."""
    dt, n = 0.01, 5001  # the paper's grid: T = 50 s, bins every 0.02 Hz
    t = np.arange(n) * dt
    waves = {1.2: 0.7, 4.98: 0.3, 5.0: 0.5, 12.0: 0.2, 30.0: 0.9}  # Hz: amplitude; 5.0 is on the split
    x = sum(a * np.sin(2 * np.pi * f * t + 0.3) for f, a in waves.items())
    ride = RideMetrics.from_records(np.stack([x] * 4)[None], dt, RideBands())
    expected = {"primary": 0.7**2 / 2 + 0.3**2 / 2, "secondary": 0.5**2 / 2 + 0.2**2 / 2}
    for band, ms in expected.items():
        for s in RIDE_SIGNALS:
            # 1e-12: the periodogram of whole periods is exact; what remains is the FFT's rounding
            assert ride.band(band)[s][0] ** 2 == pytest.approx(ms, rel=1e-12)
    assert ride.band("total")["heave"][0] ** 2 == pytest.approx(sum(expected.values()), rel=1e-12)


def test_frequency_domain_bands_add_up_to_the_whole_band():
    fe = frequency_evaluate([Design(), SOFT])
    rms = fe.ride.rms  # (D, 3, 4)
    # 1e-9 (the acceptance's): the three sums are taken with separate masks over the same lines
    np.testing.assert_allclose(rms[:, 0] ** 2 + rms[:, 1] ** 2, rms[:, 2] ** 2, rtol=1e-9)
    # The Wk-weighted seat over the record's whole span [0, 50) Hz is the comfort estimate a_w, a
    # separate sum: every line folds below the Nyquist frequency, and the Newmark response at exactly
    # 50 Hz is zero (the warped frequency tan(π/2) is infinite). 1e-12: two sums of the same terms.
    wide = frequency_evaluate([Design()], ride_bands=(0.0, 5.0, 50.0)).ride.band("total")["seat_wk"][0]
    assert wide == pytest.approx(fe.comfort.a_w[0, 0], rel=1e-12)


def test_time_domain_bands_add_up_and_agree_with_the_frequency_domain():
    """The periodic Newmark records over 50 realizations against the expected value of the same
    records (the frequency domain's Newmark discretisation), band by band and signal by signal."""
    R = 50
    ev = evaluate([Design()], fidelity=TimeFidelity(realizations=R, seed=3, engine="periodic"), comfort=True)
    fe = frequency_evaluate([Design()])
    ms = ev.comfort.ride.rms[0] ** 2  # (R, 3, 4)
    # 1e-12: primary, secondary and total are sums of the same periodogram over disjoint bins
    np.testing.assert_allclose(ms[:, 0] + ms[:, 1], ms[:, 2], rtol=1e-12)
    mean, sem = ms.mean(axis=0), ms.std(axis=0, ddof=1) / np.sqrt(R)
    z = np.abs(mean - fe.ride.rms[0] ** 2) / sem
    # 4.5 standard errors: the expected mean square is the frequency-domain value exactly, and 12
    # comparisons at 4.5 sigma fail by chance with probability below 1e-4
    assert z.max() < 4.5, z


def test_every_engine_gives_the_same_bands():
    def bands(engine):
        fidelity = TimeFidelity(realizations=2, seed=5, engine=engine)
        return evaluate([Design(), SOFT], fidelity=fidelity, comfort=True).comfort.ride.rms
    periodic = bands("periodic")
    for engine in ("recurrence", "compiled"):
        other = bands(engine)
        # 1e-9: the engines agree to rounding on the linear car (test_golden: 1e-10 on the objectives)
        np.testing.assert_allclose(other, periodic, rtol=1e-9)


def test_nonlinear_car_bands_add_up_and_default_edges():
    car = Vehicle(bump_gap=0.03, bump_stiffness=2e5)
    ev = evaluate([Design()], vehicle=car, fidelity=TimeFidelity(realizations=2, seed=1), comfort=True,
                  road=Road(road_class="D", duration=10.0))
    ms = ev.comfort.ride.rms ** 2
    np.testing.assert_allclose(ms[..., 0, :] + ms[..., 1, :], ms[..., 2, :], rtol=1e-12)  # as above
    assert ev.comfort.ride.bands.edges == (0.5, 5.0, 25.0)
    out = ev.to_dict()["ride"]
    assert out["primary"]["band_hz"] == [0.5, 5.0] and out["secondary"]["band_hz"] == [5.0, 25.0]


@pytest.mark.parametrize("edges", [(5.0, 0.5, 25.0), (0.5, 5.0, 5.0), (-1.0, 5.0, 25.0), (0.5, float("nan"), 25.0),
                                   (0.5, 5.0), "a,b,c"])
def test_bad_edges_are_refused(edges):
    with pytest.raises(InputError, match="ride_bands"):
        RideBands.of(edges)


def test_an_edge_above_nyquist_is_refused_before_any_work():
    with pytest.raises(InputError, match="Nyquist"):
        evaluate([Design()], fidelity=TimeFidelity(realizations=1), comfort=RideBands((0.5, 5.0, 80.0)))
    with pytest.raises(InputError, match="Nyquist"):
        frequency_evaluate([Design()], ride_bands=(0.5, 5.0, 80.0))


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_reports_ride_primary_and_secondary_in_both_methods(capsys):
    rides = {}
    for method, extra in (("time", ("--realizations", "2")), ("frequency", ())):
        code, out, _ = run_cli(capsys, "evaluate", "--method", method, *extra, "--ride-bands", "1,6,20", "--json")
        assert code == 0
        rides[method] = ride = json.loads(out)["ride"]
        assert ride["primary"]["band_hz"] == [1.0, 6.0] and ride["secondary"]["band_hz"] == [6.0, 20.0]
    p, s, t = (rides["frequency"][b]["seat_wk"]["mean"] for b in ("primary", "secondary", "total"))
    assert p**2 + s**2 == pytest.approx(t**2, rel=1e-9)  # as test_frequency_domain_bands_add_up...
    # The time method reports the mean over realizations of each realization's band RMS (as F1):
    # the API's numbers at the CLI's seed 1, to 1e-12 (the same computation, JSON's 17 digits).
    api = evaluate([Design()], fidelity=TimeFidelity(realizations=2, seed=1),
                   comfort=RideBands((1.0, 6.0, 20.0))).comfort.ride
    for band in ("primary", "secondary"):
        for signal in RIDE_SIGNALS:
            assert rides["time"][band][signal]["mean"] == pytest.approx(api.band(band)[signal][0].mean(), rel=1e-12)
    code, _, err = run_cli(capsys, "evaluate", "--ride-bands", "5,1,20")
    assert code == 2 and "--ride-bands = [5.0, 1.0, 20.0] is invalid" in err  # named as the option is typed


def test_the_study_report_carries_the_ride_figures(paper_run):
    """summary.json's ride_figures of x_R and x_TP are the frequency-domain figures of those designs on
    the study's road (recomputed here through the API, to 1e-12), and report.md shows them."""
    from workbench.modal import flat_ride
    from workbench.study import load_study

    out, summary = paper_run
    study = load_study(Path(__file__).resolve().parents[1] / "studies" / "paper.toml")
    for name, design in (("x_R", summary["reference"]["design"]), ("x_TP", summary["designs_of_interest"]["x_TP"]["design"])):
        figures = summary["ride_figures"][name]
        fe = frequency_evaluate(Design(**design), road=study.road, vehicle=study.vehicle)
        assert figures["ride"]["primary"]["seat_wk"]["mean"] == pytest.approx(fe.ride.band("primary")["seat_wk"][0],
                                                                              rel=1e-12)  # the same computation
        assert figures["flat_ride"]["rear_front_ratio"] == pytest.approx(
            flat_ride(Design(**design), study.vehicle).ratio, rel=1e-12)
    report = (out / "report.md").read_text()
    assert "## What a ride engineer reads first" in report and "secondary ride 5-25 Hz, heave" in report


def test_ride_figures_are_a_frozen_result_whose_record_is_the_summarys():
    import dataclasses
    from workbench.ridesummary import RideFigures, ride_figures
    figures = ride_figures(Design(), Vehicle(), Road())
    assert isinstance(figures, RideFigures)
    with pytest.raises(dataclasses.FrozenInstanceError):
        figures.road = "another"
    with pytest.raises(ValueError):
        figures.contact_probability[0] = 0.5  # read-only
    record = figures.to_dict()
    assert set(record) == {"flat_ride", "ride", "contact_probability", "road", "absorbed_power"}
    assert record["absorbed_power"]["value"] == figures.absorbed_power and record["absorbed_power"]["unit"] == "W"
    assert list(record["contact_probability"]["mean"].values()) == figures.contact_probability.tolist()
