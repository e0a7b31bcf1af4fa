"""The defaults every face shares: the Python API, the CLI and the study files read them from here.

A seeded evaluation draws road realization r of seed S from ``SeedSequence(S, spawn_key=(r,))``
(:func:`workbench.profiles.realization_rng`), so two runs with the same (seed, realizations) see the same
roads whichever face started them.
"""

from __future__ import annotations

#: The seed of a seeded evaluation, simulation, study, sweep or sensitivity sample when none is given.
SEED = 1
#: Road realizations of an evaluation and of a study's designs of interest (the paper's 50).
REALIZATIONS = 50
#: Road realizations per design during a study's search (the paper's NSGA-II runs one).
SEARCH_REALIZATIONS = 1
#: Road realizations of a what-if sweep's time-domain points (the sweep answers in seconds).
WHATIF_REALIZATIONS = 8
#: The Newmark start: 'periodic' (the steady state of the periodic road) or 'rest'.
INITIAL = "periodic"
#: F3 conventions: the paper's signed maximum of the strokes (extension), or the largest absolute stroke.
STROKE_MODES: tuple[str, ...] = ("signed", "absolute")
#: F2 conventions: ``signed``, Eq. 25 as printed (the mean of the signed F_di/G_i); ``absolute``,
#: the mean of |F_di/G_i| (within 2 % of the paper's Table 9 for x_R).
LOAD_FACTOR_MODES: tuple[str, ...] = ("signed", "absolute")
#: How the road's velocity input is computed: exactly from its harmonics, or by differences of the samples.
ROAD_VELOCITIES: tuple[str, ...] = ("analytic", "difference")
#: The methods of an evaluation or a study's fidelity: Newmark in the time domain, or the frequency domain.
METHODS: tuple[str, ...] = ("time", "frequency")
#: The time-domain engines (:func:`workbench.evaluation.evaluate`); 'auto' picks one.
ENGINES: tuple[str, ...] = ("auto", "periodic", "recurrence", "compiled", "nonlinear")
#: The time-domain engine: 'auto' picks the fastest that applies (:func:`workbench.evaluation.resolve_engine`).
ENGINE = "auto"
