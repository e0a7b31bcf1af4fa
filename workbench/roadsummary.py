"""What ``workbench road`` reports for a road: its ISO 8608 class limits, RMS elevation and slope over its
band, and its IRI twice, in closed form and over a generated profile the Golden Car runs on (an analysis:
it synthesizes a realization and simulates; the definitions are :mod:`workbench.road` and
:mod:`workbench.iri`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.defaults import SEED
from workbench.errors import require_positive
from workbench.iri import profile_iri
from workbench.road import ROAD_CLASSES, Road, iri_from_psd, spatial_psd

#: Sample spacing at which generated profiles are simulated, m. At 25 mm the linear
#: interpolation loses under 0.5 % of amplitude at the band's top (2.83 cycles/m), where the
#: moving average has already cut it to 0.36.
GENERATED_SPACING = 0.025



def generated_profile(road: Road, *, length: float = 1000.0, seed: int = SEED, realization: int = 0,
                      spacing: float = GENERATED_SPACING) -> tuple[np.ndarray, np.ndarray]:
    """One track of a seeded realization of ``road`` in space: the harmonics (spatial frequencies
    f_k / v and amplitudes) and phases of the time domain's right track, ``length`` metres at
    ``spacing``. Returns x (m) and y (m).

    Space is the time of a road driven at 1 m/s, so the exact FFT synthesis of the time domain
    applies whenever the spatial grid is commensurate; otherwise the harmonics are summed directly.
    """
    import dataclasses

    from workbench.profiles import road_profile

    length = require_positive("length", length)
    spacing = require_positive("spacing", spacing)
    space = dataclasses.replace(road, speed=1.0, f_min=road.f_min / road.speed, f_max=road.f_max / road.speed,
                                df=road.df / road.speed, dt=spacing, duration=length)
    profile = road_profile(space, wheelbase=1.0, seed=seed, realizations=[realization])
    return profile.time, profile.displacement[0, 0]


@dataclass(frozen=True)
class RoadSummary:
    """What ``workbench road`` reports for a road: its ISO 8608 class limits and statistics."""

    road: Road
    roughness: float  # G_d(n0), m³
    class_limits: tuple[float, float]  # the class's G_d(n0) range, m³ (A from 0, H to infinity)
    rms_elevation: float  # m, over the road's spatial band
    rms_slope: float  # rad (m/m), over the band
    iri: float  # m/km, closed form
    iri_simulated: float  # m/km, over a generated profile
    simulated_length: float  # m

    def to_dict(self) -> dict:
        lo, hi = self.class_limits
        return {"road": self.road.to_dict(), "roughness_m3": self.roughness,
                "class_limits_m3": [lo, hi if math.isfinite(hi) else None],  # class H has no upper limit
                "spatial_band_cycles_per_m": [self.road.f_min / self.road.speed, self.road.f_max / self.road.speed],
                "rms_elevation_m": self.rms_elevation, "rms_slope": self.rms_slope, "iri": self.iri,
                "iri_simulated": self.iri_simulated, "simulated_length_m": self.simulated_length,
                "units": {"iri": "m/km", "roughness_m3": "G_d(n0) at n0 = 0.1 cycles/m"}}


def summarize_road(road: Road, *, seed: int = SEED, length: float = 1000.0) -> RoadSummary:
    """Class limits, RMS elevation and slope over the road's band, and its IRI (closed form and
    simulated over a ``length`` m realization)."""
    level = road.level
    geometric = ROAD_CLASSES[road.road_class]
    band = (road.f_min / road.speed, road.f_max / road.speed)
    n = road.frequencies / road.speed
    dn = road.df / road.speed
    G = spatial_psd(n, waviness=road.waviness, level=level)
    x, y = generated_profile(road, length=length, seed=seed)
    limits = (0.0 if road.road_class == "A" else geometric / 2.0, math.inf if road.road_class == "H" else 2.0 * geometric)
    return RoadSummary(road, level, limits, float(np.sqrt(np.sum(G * dn))),
                       float(np.sqrt(np.sum((2 * np.pi * n) ** 2 * G * dn))),
                       iri_from_psd(level, waviness=road.waviness, band=band), float(profile_iri(x, y)), length)
