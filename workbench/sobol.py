"""Global sensitivity: Sobol first-order and total indices over a study's design space.

For an output Y = f(X) of independent inputs X_i, uniform in the study's bounds, the first-order
index S_i = V[E(Y | X_i)] / V(Y) is the share of the variance that X_i explains alone, and the total
index S_Ti = E[V(Y | X_~i)] / V(Y) the share it takes part in, interactions included; S_Ti >= S_i
(Sobol 1993; Saltelli et al., *Global Sensitivity Analysis: The Primer*, 2008).

SALib computes both (its Saltelli/Sobol' sampling: N (k + 2) evaluations for k inputs and a base
sample N, a power of 2; Jansen's and Saltelli's estimators; 95 % intervals by bootstrap). The outputs
are the study's objectives and constrained quantities, aggregated over its conditions by the
mission's rules. Three ways to evaluate them:

* ``frequency`` (default): the frequency-domain estimate (the equivalent-linear car for a nonlinear
  vehicle), noise-free and about a millisecond a design;
* ``time``: the study's time-domain fidelity (its realizations and seed): noisy, and the noise
  enters the indices;
* ``surrogate``: the GP surrogate a screened study saved (``surrogate.json``), with its trend.

An index whose 95 % interval is wider than the index itself, and wider than
:data:`RESOLVED_WIDTH`, is not resolved by the sample: it is listed in ``warnings``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from workbench.defaults import SEED
from workbench.errors import InputError, SensitivityWarning, require_int
from workbench.study import Study

METHODS = ("frequency", "time", "surrogate")
#: Base sample sizes accepted: powers of 2 (the Sobol' sequence's balance properties need them).
MIN_SAMPLES, MAX_SAMPLES = 16, 65536
#: An interval half-width below this is a resolved index even when wider than the index (an index
#: of 0.001 ± 0.01 is resolved as negligible).
RESOLVED_WIDTH = 0.05


@dataclass(frozen=True)
class SensitivityResult:
    """Sobol indices of ``outputs`` (rows) with respect to ``inputs`` (columns).

    Attributes
    ----------
    S1, S1_conf, ST, ST_conf : ndarray, shape (n_outputs, n_inputs); the first-order and total
        indices and the half-widths of their 95 % bootstrap intervals
    samples : the base sample N; ``evaluations`` = N (k + 2)
    seconds : wall time of the evaluations and of the analysis, s
    """

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    samples: int
    evaluations: int
    seed: int
    method: str
    seconds: dict
    bounds: dict
    study: str | None = None
    conditions: tuple[str, ...] = ()
    warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        """The ``workbench sensitivity --json`` object."""
        def table(a: np.ndarray) -> dict:
            return {o: dict(zip(self.inputs, map(float, row))) for o, row in zip(self.outputs, a)}
        return {"study": self.study, "method": self.method, "samples": self.samples,
                "evaluations": self.evaluations, "seed": self.seed, "inputs": list(self.inputs),
                "outputs": list(self.outputs), "bounds": self.bounds, "conditions": list(self.conditions),
                "S1": table(self.S1), "S1_conf95": table(self.S1_conf), "ST": table(self.ST),
                "ST_conf95": table(self.ST_conf), "seconds": self.seconds, "warnings": list(self.warnings),
                "note": "Sobol indices by SALib (Saltelli sampling, bootstrap 95 % half-widths); inputs uniform "
                        "in the study's bounds"}

    def to_frame(self):
        """A pandas DataFrame: one row per (output, input), columns S1, S1_conf, ST, ST_conf."""
        import pandas as pd  # SALib's dependency
        index = pd.MultiIndex.from_product([self.outputs, self.inputs], names=["output", "input"])
        return pd.DataFrame({"S1": self.S1.ravel(), "S1_conf": self.S1_conf.ravel(), "ST": self.ST.ravel(),
                             "ST_conf": self.ST_conf.ravel()}, index=index)

    def _repr_html_(self) -> str:
        from workbench.results import frame_html
        return frame_html(self.to_frame(), f"Sobol indices, N = {self.samples} ({self.evaluations} evaluations); "
                          "_conf: the half-width of the 95 % bootstrap interval", 3)

    def plot(self, fig=None):
        """Every output's indices as paired bars (:func:`workbench.plotting.sensitivity_figure`)."""
        from workbench import plotting
        return plotting.sensitivity_figure(self, fig=fig)


def check_samples(samples: int) -> int:
    n = require_int("samples", samples, MIN_SAMPLES)
    if n > MAX_SAMPLES or n & (n - 1):
        raise InputError("samples", samples, f"a power of 2 from {MIN_SAMPLES} to {MAX_SAMPLES}")
    return n


#: Samples per call of the function: the progress steps. A multiple of the engines' design batches (4, and the
#: equivalent linearization's 64), so the numbers are those of one call over all samples.
SOBOL_BLOCK = 256


def sobol_indices(function: Callable[[np.ndarray], np.ndarray], inputs: Sequence[str], lower, upper, *,
                  outputs: Sequence[str], samples: int = 512, seed: int = SEED, method: str = "function",
                  study: str | None = None, conditions: Sequence[str] = (),
                  progress: Callable[[int], None] | None = None) -> SensitivityResult:
    """Sobol indices of ``function`` (X (n, k) -> Y (n, m)) over the box [lower, upper] by SALib; ``progress``
    is called with the number of samples evaluated, block by block (:data:`SOBOL_BLOCK`)."""
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    n = check_samples(samples)
    seed = require_int("seed", seed, 0)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    problem = {"num_vars": len(inputs), "names": list(inputs), "bounds": np.stack([lower, upper], -1).tolist()}
    X = sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    t0 = time.perf_counter()
    blocks = []
    for i in range(0, len(X), SOBOL_BLOCK):
        blocks.append(np.asarray(function(X[i:i + SOBOL_BLOCK]), dtype=float).reshape(-1, len(outputs)))
        if progress is not None:
            progress(len(blocks[-1]))
    Y = np.concatenate(blocks)
    t1 = time.perf_counter()
    if not np.all(np.isfinite(Y)):
        raise InputError("outputs", "NaN or Inf", "finite values at every sample")
    S = [analyze.analyze(problem, Y[:, j], calc_second_order=False, conf_level=0.95, seed=seed + j,
                         print_to_console=False) for j in range(Y.shape[1])]
    t2 = time.perf_counter()
    arrays = {k: np.array([s[k] for s in S]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    notes = []
    for j, o in enumerate(outputs):
        if np.ptp(Y[:, j]) == 0.0:
            notes.append(f"{o} does not vary over the box: its indices are undefined")
        for kind in ("S1", "ST"):
            for i, name in enumerate(inputs):
                index, half = arrays[kind][j, i], arrays[kind + "_conf"][j, i]
                if half > abs(index) and half > RESOLVED_WIDTH:
                    notes.append(f"{kind} of {o} to {name} = {index:.3f} ± {half:.3f}: the interval is wider than "
                                 f"the index (increase the samples from {n})")
    for note in notes:
        warnings.warn(note, SensitivityWarning, stacklevel=3)
    return SensitivityResult(tuple(inputs), tuple(outputs), samples=n, evaluations=len(X), seed=seed, method=method,
                             seconds={"evaluation": t1 - t0, "analysis": t2 - t1},
                             bounds={k: [float(a), float(b)] for k, a, b in zip(inputs, lower, upper)},
                             study=study, conditions=tuple(conditions), warnings=tuple(notes), **arrays)


def sensitivity(study: Study, *, samples: int = 512, method: str = "frequency", seed: int = SEED,
                surrogate: str | Path | None = None, progress: Callable[[int], None] | None = None) -> SensitivityResult:
    """Sobol indices of a study's objectives and constrained quantities over its design space and
    conditions (module docstring). ``surrogate``: the ``surrogate.json`` of a screened study, for
    ``method='surrogate'``; ``progress``: called with the samples evaluated, block by block."""
    from workbench.studyeval import make_evaluator

    if method not in METHODS:
        raise InputError("method", method, " or ".join(repr(m) for m in METHODS))
    quantities = sorted({c.quantity for c in study.constraints})
    outputs = ("F1", "F2", "F3", *quantities)
    space = study.space
    conditions = () if study.mission is None else tuple(c.name for c in study.mission.conditions)
    if method == "surrogate":
        function, outputs = _surrogate_function(study, surrogate)
    else:
        if surrogate is not None:
            raise InputError("surrogate", str(surrogate), "none unless method is 'surrogate'")
        if method == "frequency":
            if study.comfort == "vdv":
                raise InputError("objectives.comfort", study.comfort, "'a_w' or 'a_v' for the frequency-domain "
                                 "indices (the VDV has no frequency-domain estimate: use method 'time')")
            evaluator = make_evaluator(study, fidelity={"method": "frequency", "discretisation": "newmark"})
        else:
            doi = study.designs_of_interest  # a frequency-fidelity study: its designs-of-interest fidelity
            evaluator = make_evaluator(study, fidelity=study.fidelity if study.fidelity["method"] == "time" else {
                "method": "time", "realizations": doi["realizations"], "seed": doi["seed"], "initial": "periodic"})

        def function(X: np.ndarray) -> np.ndarray:
            F, _, records, _ = evaluator(X)
            return np.column_stack([F] + [[r["constraints"][q] for r in records] for q in quantities])
    return sobol_indices(function, space.names, space.lower, space.upper, outputs=outputs, samples=samples,
                         seed=seed, method=method, study=study.name, conditions=conditions, progress=progress)


def _surrogate_function(study: Study, path: str | Path | None):
    from surrogates.gp import SurrogateModel
    from workbench.screened import surrogate_trend

    if path is None:
        raise InputError("surrogate", None, "the surrogate.json a screened study wrote, for method 'surrogate'")
    model = SurrogateModel.load(path)
    if model.lower.shape != study.space.lower.shape or not (np.allclose(model.lower, study.space.lower)
                                                            and np.allclose(model.upper, study.space.upper)):
        raise InputError("surrogate", str(path), f"a surrogate of this study's design space ({study.name}: "
                         f"bounds {study.space.bounds_dict()})")
    trend = surrogate_trend(study)

    def function(X: np.ndarray) -> np.ndarray:
        return model.predict(X, trend=None if trend is None else trend(X))[0]
    return function, model.names
