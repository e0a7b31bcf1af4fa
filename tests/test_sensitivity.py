"""Sobol sensitivity (workbench.sobol): the Ishigami function's known indices, the paper's
design space in the frequency and time domains, a surrogate against its trend, and the CLI."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.errors import InputError, SensitivityWarning
from workbench.sobol import sensitivity, sobol_indices
from workbench.study import load_study

ROOT = Path(__file__).resolve().parents[1]


def ishigami_exact(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total indices of sin x1 + a sin² x2 + b x3⁴ sin x1 on [-π, π]³ (Ishigami and
    Homma 1990; the variances as in Saltelli et al. 2008, section 4.6)."""
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_ishigami_indices_within_salib_intervals():
    def ishigami(X):
        return np.sin(X[:, 0]) + 7.0 * np.sin(X[:, 1]) ** 2 + 0.1 * X[:, 2] ** 4 * np.sin(X[:, 0])
    r = sobol_indices(ishigami, ("x1", "x2", "x3"), [-math.pi] * 3, [math.pi] * 3, outputs=("y",), samples=1024)
    S1, ST = ishigami_exact()
    # The acceptance: the exact indices lie within SALib's 95 % intervals
    assert np.all(np.abs(r.S1[0] - S1) <= r.S1_conf[0]), (r.S1, r.S1_conf, S1)
    assert np.all(np.abs(r.ST[0] - ST) <= r.ST_conf[0]), (r.ST, r.ST_conf, ST)
    assert r.evaluations == 1024 * 5 and r.to_frame().loc[("y", "x2"), "S1"] == r.S1[0, 1]


def _sane(r):
    """Indices in [0, 1] and ST >= S1, each within its interval."""
    assert np.all(r.S1 - r.S1_conf <= 1.0) and np.all(r.S1 + r.S1_conf >= 0.0)
    assert np.all(r.ST - r.ST_conf <= 1.0) and np.all(r.ST + r.ST_conf >= 0.0)
    assert np.all(r.ST + r.ST_conf >= r.S1 - r.S1_conf)


def test_paper_space_in_the_frequency_domain():
    study = load_study(ROOT / "studies" / "paper.toml")
    with pytest.warns(SensitivityWarning):  # N = 64 leaves some intervals wider than their indices
        r = sensitivity(study, samples=64)
    assert r.inputs == study.space.names and r.outputs == ("F1", "F2", "F3")
    _sane(r)
    # F3, the front stroke's peak, is the front damper's: more than half its variance (the rear
    # parameters cannot move the front wheel's stroke beyond the pitch coupling)
    assert r.S1[2, r.inputs.index("c_front")] - r.S1_conf[2, r.inputs.index("c_front")] > 0.5


def test_paper_space_in_the_time_domain():
    study = load_study(ROOT / "studies" / "paper.toml")
    with pytest.warns(SensitivityWarning):
        r = sensitivity(study, samples=16, method="time")
    assert r.method == "time" and r.evaluations == 16 * 8
    _sane(r)


def test_a_surrogate_reproduces_the_indices_of_its_trend(tmp_path):
    """A GP trained on data equal to its trend (plus 1e-6 of noise) predicts the trend: its indices
    are the trend's, from the same sample."""
    from surrogates.gp import SurrogateModel
    from workbench.screened import surrogate_trend

    study = load_study(ROOT / "studies" / "paper-surrogate.toml")
    trend = surrogate_trend(study)
    X = np.random.default_rng(0).uniform(study.space.lower, study.space.upper, (30, study.space.n_var))
    T = trend(X)
    Y = T * (1 + 1e-6 * np.random.default_rng(1).standard_normal(T.shape))
    SurrogateModel(study.space.lower, study.space.upper, n_restarts=0).fit(X, Y, trend=T).save(tmp_path / "s.json")
    with pytest.warns(SensitivityWarning):
        got = sensitivity(study, samples=32, method="surrogate", surrogate=tmp_path / "s.json")
        expected = sobol_indices(trend, study.space.names, study.space.lower, study.space.upper,
                                 outputs=("F1", "F2", "F3"), samples=32)
    # 1e-3: the GP's residual mean is of the order of the 1e-6 noise, relative to each objective
    np.testing.assert_allclose(got.S1, expected.S1, atol=1e-3)
    np.testing.assert_allclose(got.ST, expected.ST, atol=1e-3)
    with pytest.raises(InputError, match="surrogate"):
        sensitivity(load_study(ROOT / "studies" / "nonlinear.toml"), samples=16, method="surrogate",
                    surrogate=tmp_path / "s.json")


@pytest.mark.parametrize("samples", [100, 8, 2**17, "x"])
def test_bad_sample_sizes_are_refused(samples):
    with pytest.raises(InputError, match="samples"):
        sensitivity(load_study(ROOT / "studies" / "paper.toml"), samples=samples)


def test_cli_json_and_figure(tmp_path, capsys):
    code = main(["sensitivity", str(ROOT / "studies" / "paper.toml"), "--samples", "32", "--json",
                 "--plot", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["evaluations"] == 32 * 8 and out["outputs"] == ["F1", "F2", "F3"]
    assert set(out["S1"]["F1"]) == set(out["inputs"]) and out["warnings"]  # N = 32 does not resolve them all
    assert (tmp_path / "sensitivity.png").stat().st_size > 10_000
    assert main(["sensitivity", str(ROOT / "studies" / "paper.toml"), "--samples", "100"]) == 2
    assert "power of 2" in capsys.readouterr().err
