"""Measured element curves: a damper's force against its velocity (a dyno sheet) and a stop's force against
its deflection beyond the gap, per axle; docs/method.md "Measured curves".

A curve is its points, piecewise linear between them and extrapolated from its end segments; the element
laws read it as a table of slopes and hinges (:func:`workbench.elements.table_law`), which
:meth:`Curve.table` builds. The rules (:meth:`Curve.__post_init__`), each refused with the file and the
line of the point (or its index in an array):

* at least 3 points and at most :data:`~workbench.elements.MAX_CURVE_POINTS`, every value finite;
* the abscissa (velocity, m/s, > 0 in extension; or deflection beyond the gap, m, from 0) strictly
  increasing, and the force (N) too;
* the curve through (0, 0) within :data:`ORIGIN_TOLERANCE` (its value at zero, a dyno's offset, is then
  taken off: the law passes through the origin exactly).

A damper curve is scaled by the design's damping over the curve's own slope at zero
(:attr:`Curve.slope_at_zero`, the mean of the compression and rebound slopes there, as the formula damper's
c is the mean of c_compression and c_rebound): at the design's c equal to it, the curve as measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from workbench.elements import MAX_CURVE_POINTS, TABLE_KNOTS, TABLE_WIDTH
from workbench.errors import InputError

#: How far from the origin a curve may pass at zero, N: a dyno's offset (its friction, a gas force left in).
ORIGIN_TOLERANCE = 1.0

#: The kinds of curve: what the abscissa is, in which unit, and the vehicle fields of that kind.
KINDS = {"damper": ("velocity", "m/s"), "stop": ("deflection", "m")}
PLURALS = {"velocity": "velocities", "deflection": "deflections"}

#: The vehicle fields that hold curves, with their kind.
CURVE_FIELDS: dict[str, str] = {"damper_curve_front": "damper", "damper_curve_rear": "damper",
                                "bump_curve_front": "stop", "bump_curve_rear": "stop",
                                "rebound_curve_front": "stop", "rebound_curve_rear": "stop"}


@dataclass(frozen=True)
class Curve:
    """A measured curve: ``x`` the velocity (m/s, > 0 in extension) of a damper or the deflection beyond the
    gap (m) of a stop, ``force`` (N, a damper's > 0 in extension, a stop's > 0 as it pushes). ``source``
    (where it came from) and ``where`` (each point's file and line) name the points in errors and records;
    they are not part of the curve's identity."""

    kind: str
    x: tuple[float, ...]
    force: tuple[float, ...]
    source: str = field(default="", compare=False)
    where: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError("curve kind", self.kind, "'damper' or 'stop'")
        object.__setattr__(self, "x", tuple(float(v) for v in self.x))
        object.__setattr__(self, "force", tuple(float(v) for v in self.force))
        name, unit = KINDS[self.kind]
        n = len(self.x)
        at = lambda i: self.where[i] if self.where else f"{self.source or 'curve'}: point {i + 1}"  # noqa: E731
        if len(self.force) != n:
            raise InputError(self.source or "curve", f"{n} {PLURALS[name]} and {len(self.force)} forces", "one force per point")
        if not 3 <= n <= MAX_CURVE_POINTS:
            raise InputError(self.source or "curve", f"{n} points",
                             f"from 3 to {MAX_CURVE_POINTS} points of {name} ({unit}) and force (N)")
        for i, (x, F) in enumerate(zip(self.x, self.force)):
            if not (math.isfinite(x) and math.isfinite(F)):
                raise InputError(at(i), f"{x:g}, {F:g}", f"finite numbers: {name} ({unit}), force (N)")
            if self.kind == "stop" and x < 0.0:
                raise InputError(at(i), f"deflection {x:g} m", "a deflection beyond the gap >= 0 m (the stop is "
                                 "not in contact before it)")
            if i and x <= self.x[i - 1]:
                raise InputError(at(i), f"{name} {x:g} {unit}", f"a {name} above the previous point's "
                                 f"{self.x[i - 1]:g} {unit} ({PLURALS[name]} strictly increasing)")
            if i and F <= self.force[i - 1]:
                raise InputError(at(i), f"force {F:g} N at {x:g} {unit}", f"a force above the previous point's "
                                 f"{self.force[i - 1]:g} N (force increasing with {name})")
        j = self._segment(0.0)
        if abs(self.offset) > ORIGIN_TOLERANCE:
            raise InputError(f"{at(j)} to {at(j + 1).rsplit(': ', 1)[-1]}", f"force {self.offset:.4g} N at zero "
                             f"{name}", f"a curve through (0, 0) within {ORIGIN_TOLERANCE:g} N")

    def _segment(self, x: float) -> int:
        """The segment whose line gives the curve at x: the one holding it, or an end one beyond the points."""
        return int(np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.x) - 2))

    @property
    def slopes(self) -> np.ndarray:
        """Each segment's slope, N s/m or N/m."""
        return np.diff(self.force) / np.diff(self.x)

    @property
    def offset(self) -> float:
        """The curve's force at zero, N (taken off: the law passes through the origin)."""
        j = self._segment(0.0)
        return self.force[j] + self.slopes[j] * (0.0 - self.x[j])

    def _sides(self) -> tuple[float, float]:
        """The slopes just left and right of zero."""
        s, x = self.slopes, self.x
        right = self._segment(0.0)
        left = right - 1 if x[right] == 0.0 and right > 0 else right
        return float(s[left]), float(s[right])

    @property
    def slope_at_zero(self) -> float:
        """The mean of the slopes just left and right of zero: a damper curve's own damping, N s/m."""
        left, right = self._sides()
        return 0.5 * (left + right)

    def table(self) -> np.ndarray:
        """The curve as the laws read it (:func:`workbench.elements.table_law`), shape (TABLE_WIDTH,): the
        slopes left and right of zero, then the hinges' abscissae and changes of slope outwards. A stop's
        curve acts beyond the gap only: its left slope is its right one and it has no hinge at or below 0."""
        left, right = self._sides()
        if self.kind == "stop":
            left = right
        out = np.zeros(TABLE_WIDTH)
        out[0], out[1] = left, right
        s = self.slopes
        hinges = [(t, s[m] - s[m - 1] if t > 0.0 else s[m - 1] - s[m])
                  for m, t in enumerate(self.x[1:-1], start=1) if t != 0.0 and (t > 0.0 or self.kind == "damper")]
        for j, (t, w) in enumerate(hinges):
            out[2 + j], out[2 + TABLE_KNOTS + j] = t, w
        return out

    def __call__(self, x) -> np.ndarray:
        """The curve's force at x (N), its offset at zero taken off: what the laws use (a stop's only beyond
        its gap, x > 0)."""
        j = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.x) - 2)
        xs, Fs = np.asarray(self.x), np.asarray(self.force)
        return Fs[j] + self.slopes[j] * (np.asarray(x, dtype=float) - xs[j]) - self.offset

    def to_dict(self) -> dict:
        """The points, as a vehicle file or a study gives them inline (the identity of the curve)."""
        name, _ = KINDS[self.kind]
        return {name: list(self.x), "force": list(self.force)}

    def describe(self) -> str:
        """A few words for a text header: its points and its file's name."""
        where = f" of {Path(self.source).name}" if self.source and self.source != "table" else ""
        return f"{len(self.x)} points{where}"


def read_curve_csv(path: str | Path, kind: str, option: str) -> Curve:
    """A curve from a two-column CSV file: velocity (m/s) or deflection beyond the gap (m), then force (N);
    a first line that is not numbers is a header, '#' starts a comment. Errors name the file and the line."""
    from workbench.profiles import _csv_rows
    path = Path(path)
    name, unit = KINDS[kind]
    words = f"two numbers: {name} ({unit}), force (N)"
    points, where = [], []
    for number, line, values in _csv_rows(path, option, words):
        if len(values) != 2:
            raise InputError(f"{path}: line {number}", line, words)
        points.append(values)
        where.append(f"{path}: line {number}")
        if len(points) > MAX_CURVE_POINTS:
            raise InputError(f"{path}: line {number}", f"point {len(points)}", f"at most {MAX_CURVE_POINTS} points "
                             f"(resample a long record to the velocities of a dyno sheet)")
    xs, Fs = zip(*points) if points else ((), ())
    return Curve(kind, xs, Fs, source=str(path), where=tuple(where))


def as_curve(value, name: str, base: Path | None = None) -> Curve | None:
    """The curve of vehicle field ``name``: a :class:`Curve`, the path of a CSV file (relative to ``base``,
    default the working folder), or a table of arrays ``{velocity = [...], force = [...]}``
    (``deflection`` for a stop)."""
    if value is None or isinstance(value, Curve):
        return value
    try:
        return _read(value, name, base)
    except InputError as exc:
        if exc.parameter.startswith(f"vehicle.{name}"):
            raise
        raise InputError(f"vehicle.{name}: {exc.parameter}", exc.value, exc.accepted) from None


def _read(value, name: str, base: Path | None) -> Curve:
    kind = CURVE_FIELDS[name]
    axis, unit = KINDS[kind]
    if isinstance(value, (str, Path)):
        path = Path(value)
        return read_curve_csv(path if path.is_absolute() or base is None else base / path, kind, f"vehicle.{name}")
    if isinstance(value, Mapping):
        extra = set(value) - {axis, "force"}
        if extra or axis not in value or "force" not in value:
            raise InputError(f"vehicle.{name}", ", ".join(sorted(value)), f"a table of two arrays, {axis} ({unit}) "
                             "and force (N)")
        xs, Fs = value[axis], value["force"]
        if not all(isinstance(a, (list, tuple)) for a in (xs, Fs)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in (*xs, *Fs)):
            raise InputError(f"vehicle.{name}", value, f"arrays of numbers: {axis} ({unit}) and force (N)")
        return Curve(kind, tuple(xs), tuple(Fs), source="table", where=tuple(f"point {i + 1}" for i in range(len(xs))))
    raise InputError(f"vehicle.{name}", value, f"the path of a CSV file ({axis}, force) or a table {{{axis} = [...], "
                     "force = [...]}")
