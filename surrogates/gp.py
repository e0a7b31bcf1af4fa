"""Gaussian-process surrogates of the time-domain objectives (scikit-learn conventions).

One :class:`sklearn.gaussian_process.GaussianProcessRegressor` per objective: a multi-output
GPR shares one kernel, and F1, F2 and F3 vary on different length scales. Kernel: constant ×
anisotropic Matérn (ν = 5/2) + white noise. The white-noise level is what the GP must know about
the realization scatter: with R realizations per design it starts at the measured variance of the
mean and is fitted. Inputs are the design variables scaled to the unit box, logarithmically (the
dynamics depend on ratios of stiffness and damping); targets are normalised.

Optionally (``trend``) the GP models the residual y − t(x) of a cheap trend t: the
frequency-domain estimate of the same objective, strongly correlated with the time-domain value
(multi-fidelity by a known mean function).

Diagnostics: leave-one-out predictions from the fitted hyper-parameters in closed form
(Rasmussen & Williams 2006, Eq. 5.12): μ_-i = y_i − [K⁻¹y]_i/[K⁻¹]_ii, σ²_-i = 1/[K⁻¹]_ii, giving
R² and standardised residuals, which are N(0, 1) for a well-calibrated model.

Persistence without pickle: :meth:`SurrogateModel.to_json` stores hyper-parameters and training
data; :meth:`SurrogateModel.from_json` validates the file and refits with the stored
hyper-parameters frozen, which reproduces the predictions exactly.

References
----------
C. E. Rasmussen, C. K. I. Williams, Gaussian Processes for Machine Learning, MIT Press (2006).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

from workbench.errors import InputError

FORMAT = "suspension-workbench surrogate"
VERSION = 1


class SurrogateWarning(UserWarning):
    """A surrogate whose cross-validation says it is not to be trusted."""


class SurrogateFileError(InputError):
    """A surrogate file that is malformed or tampered with."""


@dataclass(frozen=True)
class Diagnostics:
    """Leave-one-out cross-validation of one objective's GP."""

    r2: float
    standardised_residuals: np.ndarray

    @property
    def trustworthy(self) -> bool:
        z = self.standardised_residuals
        return bool(self.r2 > 0.5 and 0.5 < np.std(z) < 2.0)

    def to_dict(self) -> dict:
        z = self.standardised_residuals
        return {"r2": self.r2, "residual_mean": float(np.mean(z)), "residual_std": float(np.std(z)),
                "trustworthy": self.trustworthy}


#: Designs on which the kernel's hyper-parameters are estimated (evenly spaced in training order: the
#: initial sample and every infill batch); the GP then conditions on all the designs with them. The
#: likelihood and its gradient cost O(n³ + n² d) per evaluation, most of a surrogate iteration's fit
#: beyond this size (docs/studies.md, "Where a surrogate study's time goes").
HYPER_SUBSET = 100


class ObjectiveGP:
    """GP of one objective over the design variables.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        The design box (d = 6, or more with vehicle variables); inputs are mapped to [0, 1] on a log scale.
    n_restarts : int
        Restarts of the marginal-likelihood optimiser.
    random_state : int
        Seed of those restarts.
    """

    def __init__(self, lower, upper, *, n_restarts: int = 2, random_state: int = 0) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.n_restarts = n_restarts
        self.random_state = random_state

    def _scale(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return (np.log(X) - np.log(self.lower)) / (np.log(self.upper) - np.log(self.lower))

    def _kernel(self, noise: float):
        return (ConstantKernel(1.0, (1e-3, 1e3)) * Matern(length_scale=np.full(self.lower.size, 0.5), length_scale_bounds=(1e-2, 1e2),
                                                           nu=2.5)
                + WhiteKernel(noise_level=max(noise, 1e-6), noise_level_bounds=(1e-8, 1e1)))

    def fit(self, X, y, *, noise_var=None, trend=None, kernel=None, initial=None) -> "ObjectiveGP":
        """Fit to designs X (n, d) and objective values y (n,).

        ``noise_var`` (n,) is the variance of each y (of the mean over realizations), or None;
        ``trend`` (n,) a known mean function at X; ``kernel`` a fitted kernel to reuse with its
        hyper-parameters frozen (used when loading); ``initial`` a fitted kernel whose
        hyper-parameters start the likelihood optimisation (a warm start), else the defaults.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        y = np.asarray(y, dtype=float).ravel()
        if X.shape[0] != y.size or X.shape[0] < 3:
            raise InputError("training set", f"{X.shape[0]} designs, {y.size} values", "at least 3 pairs")
        self.trend_ = trend is not None
        r = y - (np.asarray(trend, dtype=float) if trend is not None else 0.0)
        self.y_mean_, self.y_std_ = float(r.mean()), float(r.std()) or 1.0
        z = (r - self.y_mean_) / self.y_std_
        noise = 1e-4 if noise_var is None else float(np.mean(noise_var)) / self.y_std_**2
        U = self._scale(X)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sklearn's convergence chatter at the hyper-parameter bounds
            if kernel is None:  # estimate the hyper-parameters (on at most HYPER_SUBSET designs)
                n = len(z)
                sub = np.unique(np.linspace(0, n - 1, HYPER_SUBSET).round().astype(int)) if n > HYPER_SUBSET \
                    else np.arange(n)
                # a warm start begins at the previous fit's optimum, which a few added designs move little
                hyper = GaussianProcessRegressor(self._kernel(noise) if initial is None else initial, normalize_y=False,
                                                 n_restarts_optimizer=self.n_restarts if initial is None else 0,
                                                 random_state=self.random_state).fit(U[sub], z[sub])
                kernel = hyper.kernel_
            gp = GaussianProcessRegressor(kernel, normalize_y=False, optimizer=None).fit(U, z)
        self.gp_ = gp
        self.X_, self.y_ = X, y
        self.trend_values_ = None if trend is None else np.asarray(trend, dtype=float)
        return self

    def predict(self, X, *, trend=None) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation at designs X (n, 6), in the objective's units."""
        if self.trend_ and trend is None:
            raise InputError("trend", None, "the trend values at X (this GP was fitted with a trend)")
        mu, sd = self.gp_.predict(self._scale(X), return_std=True)
        base = np.asarray(trend, dtype=float) if self.trend_ else 0.0
        return base + self.y_mean_ + self.y_std_ * mu, self.y_std_ * sd

    def diagnostics(self) -> Diagnostics:
        """Closed-form leave-one-out residuals (Rasmussen & Williams Eq. 5.12)."""
        K = self.gp_.kernel_(self.gp_.X_train_)
        Kinv = np.linalg.inv(K)
        alpha = Kinv @ self.gp_.y_train_
        d = np.diag(Kinv)
        mu_loo = self.gp_.y_train_ - alpha / d
        sd_loo = np.sqrt(1.0 / d)
        z = (self.gp_.y_train_ - mu_loo) / sd_loo
        y = self.gp_.y_train_
        r2 = 1.0 - np.sum((y - mu_loo) ** 2) / np.sum((y - y.mean()) ** 2)
        return Diagnostics(float(r2), z)

    def state(self) -> dict:
        return {"kernel_theta": self.gp_.kernel_.theta.tolist(), "y_mean": self.y_mean_, "y_std": self.y_std_,
                "trend": self.trend_}


class SurrogateModel:
    """One GP per output (scikit-learn style: ``fit`` returns self, state ends in ``_``): by default the
    three objectives; ``names`` other outputs, for example a study's constrained quantities."""

    def __init__(self, lower, upper, *, n_restarts: int = 2, random_state: int = 0,
                 names: tuple[str, ...] = ("F1", "F2", "F3")) -> None:
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.n_restarts = n_restarts
        self.random_state = random_state
        self.names = tuple(names)

    def fit(self, X, Y, *, noise_var=None, trend=None, warm_start: "SurrogateModel | None" = None,
            frozen: "SurrogateModel | None" = None) -> "SurrogateModel":
        """X (n, d), Y (n, k) with k = len(names); noise_var and trend (n, k) or None. ``warm_start``: a
        fitted model of the same outputs whose hyper-parameters start each GP's optimisation; ``frozen``:
        one whose hyper-parameters are kept as they are (the GPs only condition on the new data)."""
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2 or Y.shape[1] != len(self.names):
            raise InputError("Y", f"array of shape {Y.shape}", f"shape (n, {len(self.names)}): " + ", ".join(self.names))
        self.models_ = []
        for j in range(len(self.names)):
            gp = ObjectiveGP(self.lower, self.upper, n_restarts=self.n_restarts, random_state=self.random_state + j)
            gp.fit(X, Y[:, j], noise_var=None if noise_var is None else np.asarray(noise_var)[:, j],
                   trend=None if trend is None else np.asarray(trend)[:, j],
                   initial=None if warm_start is None else warm_start.models_[j].gp_.kernel_,
                   kernel=None if frozen is None else frozen.models_[j].gp_.kernel_)
            self.models_.append(gp)
        return self

    def predict(self, X, *, trend=None) -> tuple[np.ndarray, np.ndarray]:
        """Means and standard deviations, each (n, k)."""
        out = [m.predict(X, trend=None if trend is None else np.asarray(trend)[:, j]) for j, m in enumerate(self.models_)]
        return np.stack([o[0] for o in out], -1), np.stack([o[1] for o in out], -1)

    def diagnostics(self, *, warn: bool = True) -> dict[str, Diagnostics]:
        diag = {n: m.diagnostics() for n, m in zip(self.names, self.models_)}
        if warn:
            for n, d in diag.items():
                if not d.trustworthy:
                    warnings.warn(f"the GP of {n} is not to be trusted: leave-one-out R² = {d.r2:.2f}, standardised "
                                  f"residual sd = {np.std(d.standardised_residuals):.2f} (want R² > 0.5, sd in 0.5-2)",
                                  SurrogateWarning, stacklevel=2)
        return diag

    # -- persistence -------------------------------------------------------------------------
    def to_json(self) -> str:
        m0 = self.models_[0]
        return json.dumps({
            "format": FORMAT, "version": VERSION, "lower": self.lower.tolist(), "upper": self.upper.tolist(),
            "X": m0.X_.tolist(), "Y": np.stack([m.y_ for m in self.models_], -1).tolist(),
            "trend": None if not m0.trend_ else np.stack([m.trend_values_ for m in self.models_], -1).tolist(),
            "models": [m.state() for m in self.models_],
        })

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json())

    @classmethod
    def from_json(cls, text: str, *, source: str = "surrogate") -> "SurrogateModel":
        """Rebuild from :meth:`to_json` text: validated data only, nothing is executed or unpickled."""
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SurrogateFileError(source, "(not JSON)", f"a surrogate JSON file ({exc})") from None
        _check(isinstance(data, dict) and data.get("format") == FORMAT, source, "format", data if not isinstance(
            data, dict) else data.get("format"), f"'{FORMAT}'")
        _check(data.get("version") == VERSION, source, "version", data.get("version"), f"{VERSION}")
        lower = _array(data, "lower", source, (None,))
        _check(6 <= lower.size <= 64, source, "lower", f"{lower.size} values", "6 to 64 design variables")
        upper = _array(data, "upper", source, (lower.size,))
        _check(bool(np.all(lower > 0) and np.all(upper > lower)), source, "lower/upper", [lower.tolist(), upper.tolist()],
               "0 < lower < upper")
        X = _array(data, "X", source, (None, lower.size))
        Y = _array(data, "Y", source, (X.shape[0], 3))
        trend = None if data.get("trend") is None else _array(data, "trend", source, (X.shape[0], 3))
        models = data.get("models")
        _check(isinstance(models, list) and len(models) == 3, source, "models", type(models).__name__, "3 entries")
        model = cls(lower, upper)
        model.models_ = []
        for j, state in enumerate(models):
            _check(isinstance(state, dict), source, f"models[{j}]", state, "a table")
            theta = _array(state, "kernel_theta", source, (lower.size + 2,), prefix=f"models[{j}].")
            gp = ObjectiveGP(lower, upper)
            try:  # stored data that no longer fit (an altered bound, kernel or value) are refused, not crashed on
                with np.errstate(over="raise", invalid="raise", divide="raise"):
                    kernel = gp._kernel(1e-4).clone_with_theta(theta)
                    gp.fit(X, Y[:, j], trend=None if trend is None else trend[:, j], kernel=kernel)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
                raise SurrogateFileError(f"{source}: models[{j}]", "(does not fit its training data)",
                                         f"the kernel and data that 'workbench optimize' saved ({exc})") from None
            for key in ("y_mean", "y_std"):
                value = state.get(key)
                _check(isinstance(value, (int, float)) and math.isfinite(value), source, f"models[{j}].{key}", value,
                       "a finite number")
                _check(abs(value - getattr(gp, key + "_")) <= 1e-9 * max(1.0, abs(value)), source, f"models[{j}].{key}",
                       value, "the value implied by the stored training data (the file was altered)")
            model.models_.append(gp)
        return model

    @classmethod
    def load(cls, path: str | Path) -> "SurrogateModel":
        path = Path(path)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise SurrogateFileError(str(path), "(unreadable)", f"a readable surrogate file ({exc})") from None
        return cls.from_json(text, source=str(path))


def _check(ok: bool, source: str, key: str, value, accepted: str) -> None:
    if not ok:
        raise SurrogateFileError(f"{source}: {key}", value, accepted)


def _array(data: dict, key: str, source: str, shape: tuple, prefix: str = "") -> np.ndarray:
    raw = data.get(key)
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise SurrogateFileError(f"{source}: {prefix}{key}", str(raw)[:40], "an array of numbers") from None
    ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape)) and np.all(np.isfinite(arr))
    _check(bool(ok), source, prefix + key, f"array of shape {arr.shape}", f"finite numbers of shape {shape}")
    return arr
