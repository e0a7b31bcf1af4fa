"""Gaussian-process surrogates: calibration, persistence without pickle, screening, assisted studies."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from surrogates.gp import SurrogateFileError, SurrogateModel
from surrogates.screening import select_infill
from studyfiles import small_study_text
from workbench.frequency import frequency_evaluate
from workbench.evaluation import evaluate
from workbench.vehicle import PAPER_BOUNDS
from workbench.settings import TimeFidelity

ROOT = Path(__file__).resolve().parents[1]

LO, HI = np.array(PAPER_BOUNDS.lower), np.array(PAPER_BOUNDS.upper)


@pytest.fixture(scope="module")
def data():
    """40 training and 40 test designs of the paper problem, log-uniform in the bounds (seeded)."""
    rng = np.random.default_rng(0)
    X = LO * (HI / LO) ** rng.random((40, 6))
    Xt = LO * (HI / LO) ** rng.random((40, 6))
    Y = evaluate(X, fidelity=TimeFidelity(realizations=1, seed=1)).objectives()
    Yt = evaluate(Xt, fidelity=TimeFidelity(realizations=1, seed=1)).objectives()
    T = frequency_evaluate(X, outputs="objectives").objectives()
    Tt = frequency_evaluate(Xt, outputs="objectives").objectives()
    return X, Y, T, Xt, Yt, Tt


def r2(pred, truth):
    return 1 - ((pred - truth) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0)


def test_fit_returns_self_and_interpolates_within_noise(data):
    X, Y, *_ = data
    model = SurrogateModel(LO, HI, random_state=0)
    assert model.fit(X, Y) is model
    mean, std = model.predict(X)
    for j, gp in enumerate(model.models_):
        noise_sd = np.sqrt(gp.gp_.kernel_.k2.noise_level) * gp.y_std_  # fitted white noise, objective units
        # At its training points the posterior mean lies within the noise: 4 noise sd bounds it
        # (the residual of a GP smoother is below the noise level by construction).
        assert np.all(np.abs(mean[:, j] - Y[:, j]) <= 4 * noise_sd + 1e-12), j


def test_leave_one_out_residuals_are_standard_normal(data):
    X, Y, *_ = data
    diag = SurrogateModel(LO, HI, random_state=0).fit(X, Y).diagnostics(warn=False)
    for name, d in diag.items():
        z = d.standardised_residuals
        # 40 LOO residuals: the sample mean of N(0, 1) has sd 0.16 and the sample sd has sd 0.11,
        # so ±0.45 and 0.65-1.35 are about 3 standard errors.
        assert abs(z.mean()) < 0.45 and 0.65 < z.std() < 1.35, (name, z.mean(), z.std())
        assert d.r2 > 0.8 and d.trustworthy


def test_the_frequency_trend_helps(data):
    # Multi-fidelity: with the frequency-domain estimate as the GP's mean function, held-out R² of
    # F1 and F2 rises (measured: 0.967 -> 0.997 and 0.986 -> 0.998 on these designs).
    X, Y, T, Xt, Yt, Tt = data
    plain = SurrogateModel(LO, HI, random_state=0).fit(X, Y).predict(Xt)[0]
    trend = SurrogateModel(LO, HI, random_state=0).fit(X, Y, trend=T).predict(Xt, trend=Tt)[0]
    a, b = r2(plain, Yt), r2(trend, Yt)
    assert b[0] > a[0] and b[1] > a[1], (a, b)
    assert np.all(b > 0.9)


@pytest.mark.slow
def test_saved_surrogate_predicts_identically_in_a_fresh_process(data, tmp_path):
    X, Y, T, Xt, _, Tt = data
    model = SurrogateModel(LO, HI, random_state=0).fit(X, Y, trend=T)
    path = tmp_path / "surrogate.json"
    model.save(path)
    np.save(tmp_path / "Xt.npy", Xt)
    np.save(tmp_path / "Tt.npy", Tt)
    code = ("import json, sys, numpy as np; from surrogates.gp import SurrogateModel; "
            f"m = SurrogateModel.load({str(path)!r}); "
            f"mu, sd = m.predict(np.load({str(tmp_path / 'Xt.npy')!r}), trend=np.load({str(tmp_path / 'Tt.npy')!r})); "
            "print(json.dumps([mu.tolist(), sd.tolist()]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    mu, sd = (np.array(a) for a in json.loads(out.stdout))
    mu0, sd0 = model.predict(Xt, trend=Tt)
    # Same data and hyper-parameters, refitted: identical up to the last bits of the Cholesky solve.
    np.testing.assert_allclose(mu, mu0, rtol=1e-12, atol=0)
    np.testing.assert_allclose(sd, sd0, rtol=1e-9, atol=1e-15)


def test_tampered_or_malformed_files_are_refused(data, tmp_path):
    X, Y, *_ = data
    text = SurrogateModel(LO, HI, random_state=0).fit(X, Y).to_json()
    good = json.loads(text)
    cases = {
        "not json": "{pickle: true",
        "wrong format": json.dumps({**good, "format": "something else"}),
        "python object": json.dumps({**good, "X": "__import__('os').system('touch pwned')"}),
        "bad shape": json.dumps({**good, "Y": good["Y"][:-1]}),
        "nan": json.dumps({**good, "lower": [float("nan")] * 6}).replace("NaN", "NaN"),
        "altered value": json.dumps({**good, "models": [{**good["models"][0], "y_mean": 99.0}] + good["models"][1:]}),
        "missing models": json.dumps({k: v for k, v in good.items() if k != "models"}),
    }
    for name, bad in cases.items():
        with pytest.raises(SurrogateFileError):
            SurrogateModel.from_json(bad, source=name)
    assert not Path("pwned").exists()


def test_infill_selection_prefers_hypervolume_and_skips_known():
    ideal, nadir = np.zeros(3), np.ones(3)
    front = np.array([[0.5, 0.5, 0.5]])
    cands = np.array([[1.0] * 6, [2.0] * 6, [3.0] * 6])
    pred = np.array([[0.45, 0.5, 0.5], [0.1, 0.1, 0.1], [0.9, 0.9, 0.9]])
    assert select_infill(cands, pred, front, 1, ideal=ideal, nadir=nadir) == [1]
    assert select_infill(cands, pred, front, 2, ideal=ideal, nadir=nadir, known=cands[[1]]) == [0, 2]


def small_surrogate_text(trend: str) -> str:
    return small_study_text("sur", surrogate={"enabled": True, "budget": 20, "infill": 4, "candidates": 16,
                                              "screening_generations": 4, "trend": trend, "restarts": 0})


@pytest.mark.parametrize("trend", ["none", "frequency"])
def test_surrogate_study_is_seeded_and_resumable(tmp_path, trend):
    from workbench.optimize import run_study
    from workbench.output import write_study
    from workbench.study import load_study
    p = tmp_path / "sur.toml"
    p.write_text(small_surrogate_text(trend))
    s = load_study(p)
    a = run_study(s, out=tmp_path / "a", progress=False)
    b = run_study(s, out=tmp_path / "b", progress=False)
    assert np.array_equal(a.front_X, b.front_X)
    again = run_study(s, out=tmp_path / "a", progress=False)  # resume: all from the archive
    assert again.counter.computed_time_realizations == 0 and np.array_equal(again.front_X, a.front_X)
    write_study(again, figures=False)
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["evaluations"]["optimisation_designs"] == 20  # the budget (x_R is archived as "reference")
    assert summary["evaluations"]["surrogate"] > 20  # screening predicted many more than it simulated
    # the saved model is the run's: the same text, and loaded from the file it predicts what the run's
    # model predicts on the front's designs, bit for bit
    saved = (tmp_path / "a" / "surrogate.json").read_text()
    assert saved == again.surrogate_json
    at = {"trend": np.ones((len(again.front_X), 3))} if trend != "none" else {}  # any trend: the same to both
    mean_file, sd_file = SurrogateModel.load(tmp_path / "a" / "surrogate.json").predict(again.front_X, **at)
    mean_run, sd_run = SurrogateModel.from_json(again.surrogate_json).predict(again.front_X, **at)
    np.testing.assert_array_equal(mean_file, mean_run)
    np.testing.assert_array_equal(sd_file, sd_run)
    assert mean_file.shape == (len(again.front_X), 3) and np.all(sd_file > 0)


@pytest.mark.slow
def test_the_shipped_surrogate_study_matches_plain_nsga_ii_with_a_fraction_of_its_designs(paper_run, tmp_path):
    # studies/paper-surrogate.toml against studies/paper.toml (same seed, same hypervolume box): the
    # claim of its budget. 98 % of plain's hypervolume with at most 30 % of plain's time-domain designs.
    from workbench.optimize import run_study
    from workbench.output import write_study
    from workbench.study import load_study
    _, plain = paper_run
    result = run_study(load_study(ROOT / "studies" / "paper-surrogate.toml"), out=tmp_path / "sur", progress=False,
                       log=lambda m: None)
    write_study(result, figures=False)
    sur = json.loads((tmp_path / "sur" / "summary.json").read_text())
    assert sur["hypervolume"]["nadir"] == plain["hypervolume"]["nadir"]  # the same box
    assert sur["hypervolume"]["value"] >= 0.98 * plain["hypervolume"]["archive_value"]
    assert sur["evaluations"]["optimisation_designs"] <= 0.30 * plain["evaluations"]["optimisation_designs"]
