"""The benchmarks time the work they name: every timed call synthesizes its road, none is served from the
synthesis cache (the road figure once measured a cache look-up: road_speedup 1.2 where the synthesis
itself is thousands of times faster than the direct sum). Run at a tiny size; nothing here is timed."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/ is not installed with the package

from benchmarks import runner  # noqa: E402
from workbench import profiles  # noqa: E402
from workbench.road import Road  # noqa: E402

#: A road of 2 s at 20 ms with 0.5 Hz lines: a few hundred samples and a handful of harmonics.
TINY = Road(duration=2.0, dt=0.02, df=0.5, f_min=0.5)


@pytest.fixture
def synthesis_calls(monkeypatch) -> list:
    """Each call of the road's synthesis (profiles._random_inputs, which the shared cache wraps), recorded."""
    calls = []
    inner = profiles._random_inputs

    def counted(*args, **kwargs):
        calls.append(args[2:4])  # seed, realization indices
        return inner(*args, **kwargs)
    monkeypatch.setattr(profiles, "_random_inputs", counted)
    profiles._shared_random_inputs.cache_clear()
    yield calls
    profiles._shared_random_inputs.cache_clear()


def test_every_timed_call_synthesizes_its_road(synthesis_calls):
    # The same seed and road each call, as the benchmarks call them: the warm-up and each of the
    # repeat x number timed calls synthesize (1 + 3 x 2), none is a cache hit.
    runner.best_time(lambda: profiles.road_profile(TINY, wheelbase=2.6, seed=1), repeat=3, number=2)
    assert len(synthesis_calls) == 1 + 3 * 2
    # and without best_time the cache would have served all but the first: the count above is the rule's
    profiles._shared_random_inputs.cache_clear()
    before = len(synthesis_calls)
    for _ in range(3):
        profiles.road_profile(TINY, wheelbase=2.6, seed=1)
    assert len(synthesis_calls) - before == 1


def test_the_road_benchmark_times_both_syntheses(synthesis_calls):
    figures = runner.bench_road(TINY)
    # the FFT synthesis: a warm-up and 7 repeats; the direct sum: a warm-up and 2 repeats
    assert len(synthesis_calls) == (1 + 7) + (1 + 2)
    assert figures["harmonics"] == TINY.n_harmonics and figures["samples"] == TINY.n_samples
    assert figures["road_speedup"] > 0.0
