"""Frequency-domain analysis from the CasADi model: transfer functions, response PSDs, objectives.

The harmonic road of :mod:`workbench.road` has, on its line grid f_k, two independent inputs:
the right track with PSD G_d(f_k), seen by FR and, delayed by T, by RR; and the left track with
PSD γ G_d(f_k), seen by FL and RL. The 4×4 input cross-spectral matrix is therefore

    S_u(f) = G_d(f) v_r v_rᴴ + γ(f) G_d(f) v_l v_lᴴ,
    v_r = [1, 0, 0, e^{-iωT}],  v_l = [0, 1, e^{-iωT}, 0]                (inputs FR, FL, RL, RR)

and the expected one-sided PSD of any linear output y = h(ω)ᵀ r is S_y = hᵀ S_u h̄, so the
expected mean square of y is Σ_k S_y(f_k) Δf, the same sum of lines that the time synthesis
realizes with random phases.

Two discretisations:

* ``exact``: the continuous response, Z(ω) = (K − ω²M + iωC)^{-1} (B_disp + iω B_vel) R(ω).
* ``newmark``: the response of the Newmark recurrence at Δt. Average-acceleration Newmark is
  the trapezoidal rule on (z, ż), whose frequency response is the continuous one evaluated at
  the warped frequency ω' = (2/Δt) tan(ωΔt/2) (the bilinear map), with the force still at the
  true ω (the road velocity is the analytic derivative) and ż = iω'Z, z̈ = (iω')²Z. With the
  periodic initial state, the expected time-domain mean square equals this value; what remains
  is the random cross-track terms of finite realizations. Lines above the Nyquist frequency
  alias exactly as in the sampled record, and the comfort bands see them at their alias
  frequency.

F3 is an extreme-value estimate from spectral moments m0 = Σ S Δf and m2 = Σ ω'² S Δf of each
relative displacement f_di, with zero up-crossing rate ν = √(m2/m0)/2π (Rice):

* ``F3`` (default): Davenport's expected largest peak of each wheel over the record duration
  T_r, σ (√(2 ln νT_r) + 0.5772/√(2 ln νT_r)), maximised over the wheels;
* ``F3_smooth``: the expected maximum over all four wheels together under Poisson up-crossings,
  E[max] = ∫_0^∞ 1 − exp(−T_r Σ_i ν_i e^{−u²/2σ_i²}) du, a smooth function of the design for
  NLP solvers (Davenport's formula is the asymptotic expansion of the same integral for one
  wheel).

For the absolute stroke both count crossings of ±u (rate 2ν).

References
----------
A. G. Davenport, Note on the distribution of the largest value of a random function with
application to gust loading, Proc. Inst. Civ. Eng. 28 (1964) 187-196.
S. O. Rice, Mathematical analysis of random noise, Bell Syst. Tech. J. 23-24 (1944-45).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal, Sequence

import casadi as ca
import numpy as np

from workbench.comfort import WK_TABLE, third_octave_bands
from workbench.determinism import serial_blas
from workbench.errors import InputError, NumericalError
from workbench.objectives import OBJECTIVES, StrokeMode
from workbench.road import Road
from workbench.vehicle import (
    CORNERS, DESIGN_NAMES, Design, DesignBounds, PAPER_BOUNDS, SystemMatrices, Vehicle, as_design_array,
    symbolic_model, system_matrices,
)

Discretisation = Literal["newmark", "exact"]
EULER_GAMMA = 0.5772156649015329
_SMOOTH_NODES = np.linspace(0.0, 12.0, 481)  # u/σ_ref nodes of the F3_smooth integral


def warped_omega(omega: np.ndarray, dt: float) -> np.ndarray:
    """ω' = (2/Δt) tan(ωΔt/2): the frequency at which the Newmark recurrence responds to ω, rad/s."""
    return 2.0 / dt * np.tan(np.asarray(omega, dtype=float) * dt / 2.0)


def alias_frequency(f: np.ndarray, dt: float) -> np.ndarray:
    """Frequency at which a sampled harmonic f appears, folded into [0, 1/(2Δt)], Hz."""
    fs = 1.0 / dt
    return np.abs(np.asarray(f, dtype=float) - fs * np.round(np.asarray(f, dtype=float) / fs))


def check_frequencies(f: np.ndarray, name: str = "frequencies") -> np.ndarray:
    """Validate a frequency grid: non-empty, finite, >= 0 and strictly increasing (Hz)."""
    f = np.atleast_1d(np.asarray(f, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise InputError(name, f"array of shape {f.shape}", "a non-empty 1-D grid of frequencies in Hz")
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InputError(name, f[~(np.isfinite(f) & (f >= 0))][0], "finite frequencies >= 0 Hz")
    if np.any(np.diff(f) <= 0):
        i = int(np.argmax(np.diff(f) <= 0))
        raise InputError(name, [float(f[i]), float(f[i + 1])], "a strictly increasing grid")
    return f


# --------------------------------------------------------------------------------------------
# Lines of the harmonic road
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class RoadLines:
    """The harmonic road on its line grid, with everything a frequency analysis needs.

    Attributes
    ----------
    f : ndarray, shape (F,), Hz
    omega : ndarray, shape (F,), rad/s; the true frequency of each line (force side)
    omega_sys : ndarray, shape (F,), rad/s; the frequency the structure responds at
        (ω for ``exact``, ω' for ``newmark``)
    G_right, G_left : ndarray, shape (F,), m² s
    delay_phase : ndarray, shape (F,), complex; e^{-iωT}
    band_weight : ndarray, shape (F,); Wk factor of the band holding each line (0 outside 0.1-80 Hz)
    df : float, Hz
    duration : float, s
    """

    f: np.ndarray
    omega: np.ndarray
    omega_sys: np.ndarray
    G_right: np.ndarray
    G_left: np.ndarray
    delay_phase: np.ndarray
    band_weight: np.ndarray
    df: float
    duration: float
    discretisation: str

    @functools.cached_property
    def input_vectors_flat(self) -> np.ndarray:
        """:meth:`input_vectors` as (4, F·2), columns line-major (column 2k + c: line k, track c)."""
        return self.input_vectors().transpose(1, 0, 2).reshape(4, self.f.size * 2)

    @functools.cached_property
    def force_basis(self) -> np.ndarray:
        """[v; iωv], shape (8, F·2): P_c = [B_disp, B_vel] @ force_basis for both tracks on every line."""
        return np.concatenate([self.input_vectors_flat, 1j * np.repeat(self.omega, 2) * self.input_vectors_flat])

    @functools.cached_property
    def track_bases(self) -> tuple[tuple[list[int], np.ndarray], tuple[list[int], np.ndarray]]:
        """Per track, the four rows of [r; ṙ] it drives and their basis on the lines, (4, F).

        Right track: r_FR = 1, r_RR = e^{-iωT} and their velocities iω·(...); left track: FL, RL.
        """
        e, iw = self.delay_phase, 1j * self.omega
        one = np.ones_like(e)
        return (([0, 3, 4, 7], np.stack([one, e, iw, iw * e])),
                ([1, 2, 5, 6], np.stack([one, e, iw, iw * e])))

    @functools.cached_property
    def input_basis(self) -> np.ndarray:
        """[r; ṙ] of both tracks on every line, shape (8, 2·F), track-major columns (c·F + k).

        Rows FR, FL, RL, RR displacements then velocities; track c fills only its own four rows.
        """
        F = self.f.size
        out = np.zeros((8, 2 * F), dtype=complex)
        for c, (cols, basis_c) in enumerate(self.track_bases):
            out[cols, c * F:(c + 1) * F] = basis_c
        return out

    def input_vectors(self) -> np.ndarray:
        """v_r and v_l, shape (F, 4, 2): columns right track, left track (inputs FR, FL, RL, RR)."""
        F = self.f.size
        v = np.zeros((F, 4, 2), dtype=complex)
        v[:, 0, 0] = 1.0
        v[:, 3, 0] = self.delay_phase
        v[:, 1, 1] = 1.0
        v[:, 2, 1] = self.delay_phase
        return v

    def cross_spectral_matrix(self) -> np.ndarray:
        """S_u(f_k), shape (F, 4, 4), m² s: G_d v_r v_rᴴ + γ G_d v_l v_lᴴ."""
        v = self.input_vectors()
        G = np.stack([self.G_right, self.G_left], axis=-1)  # (F, 2)
        return np.einsum("fic,fc,fjc->fij", v, G, v.conj())


def band_weights(f: np.ndarray) -> np.ndarray:
    """Wk table factor of the one-third-octave band holding each frequency (0 outside the bands)."""
    _, lower, upper = third_octave_bands()
    f = np.asarray(f, dtype=float)
    band = np.searchsorted(lower, f, side="right") - 1
    inside = (band >= 0) & (f < upper[np.clip(band, 0, None)])
    w = np.zeros(f.shape)
    w[inside] = WK_TABLE[band[inside]]
    return w


@functools.lru_cache(maxsize=64)
def road_lines(road: Road, vehicle: Vehicle, discretisation: Discretisation = "newmark") -> RoadLines:
    """The road's harmonic lines for a frequency analysis with the given discretisation (cached)."""
    if discretisation not in ("newmark", "exact"):
        raise InputError("discretisation", discretisation, "'newmark' or 'exact'")
    f = road.frequencies
    omega = 2 * np.pi * f
    T = road.delay(vehicle.wheelbase)
    if discretisation == "newmark":
        omega_sys = warped_omega(omega, road.dt)
        band_f = alias_frequency(f, road.dt)
    else:
        omega_sys = omega
        band_f = f
    return RoadLines(f, omega, omega_sys, road.psd_right(f), road.psd_left(f), np.exp(-1j * omega * T),
                     band_weights(band_f), road.df, road.duration, discretisation)


# --------------------------------------------------------------------------------------------
# Transfer functions (CasADi real block form; differentiable)
# --------------------------------------------------------------------------------------------

@functools.cache
def casadi_transfer_function() -> ca.Function:
    """``H(x, p, ω, ω_sys) -> (Re Z, Im Z)``: DOF displacements (8×4) per unit road displacement.

    Real block form of (K − ω_s²M + iω_sC) Z = (B_disp + iωB_vel):
    [[K − ω_s²M, −ω_sC], [ω_sC, K − ω_s²M]] [Re Z; Im Z] = [B_disp; ωB_vel].
    Differentiable in x and p; ``ω_sys`` = ω gives the exact response.
    """
    m = symbolic_model()
    w = ca.SX.sym("omega")
    ws = ca.SX.sym("omega_sys")
    D = m.K - ws**2 * m.M
    A = ca.blockcat([[D, -ws * m.C], [ws * m.C, D]])
    rhs = ca.vertcat(m.B_disp, w * m.B_vel)
    Z = ca.solve(A, rhs)
    return ca.Function("H", [m.x, m.p, w, ws], [Z[:8, :], Z[8:, :]],
                       ["x", "p", "omega", "omega_sys"], ["re", "im"])


@dataclass(frozen=True)
class TransferFunctions:
    """Frequency responses per unit road displacement at each wheel (inputs FR, FL, RL, RR).

    Attributes
    ----------
    f : ndarray, shape (F,), Hz
    z, zdot, zddot : ndarray, complex, shape (D, F, 8, 4)
        DOF displacement (m/m, rad/m), velocity and acceleration responses.
    seat_acceleration : ndarray, complex, shape (D, F, 4), (m/s²)/m
    stroke : ndarray, complex, shape (D, F, 4, 4), m/m; relative displacements f_d1..f_d4
    wheel_load : ndarray, complex, shape (D, F, 4, 4), N/m; F_d1..F_d4
    mean_load_factor : ndarray, complex, shape (D, F, 4), 1/m; (1/4) Σ F_di/G_i
    """

    f: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    zddot: np.ndarray
    seat_acceleration: np.ndarray
    stroke: np.ndarray
    wheel_load: np.ndarray
    mean_load_factor: np.ndarray
    discretisation: str


def transfer_functions(designs: Design | Sequence[Design] | np.ndarray, f: np.ndarray, *,
                       vehicle: Vehicle | None = None, discretisation: Discretisation = "exact",
                       dt: float = 0.01) -> TransferFunctions:
    """Transfer functions of the designs at frequencies ``f`` (Hz), by the CasADi block form.

    ``discretisation='newmark'`` gives the response of the Newmark recurrence with step ``dt``.
    Meant for plots and checks (it evaluates the CasADi function line by line); the batched
    objectives use :func:`frequency_evaluate`.
    """
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    f = check_frequencies(f)
    if discretisation not in ("newmark", "exact"):
        raise InputError("discretisation", discretisation, "'newmark' or 'exact'")
    omega = 2 * np.pi * f
    omega_sys = warped_omega(omega, dt) if discretisation == "newmark" else omega
    H = casadi_transfer_function().map(f.size * x.shape[0])
    xs = np.repeat(x.T, f.size, axis=1)
    re, im = H(xs, vehicle.to_array(), np.tile(omega, x.shape[0]), np.tile(omega_sys, x.shape[0]))
    Z = (np.asarray(re) + 1j * np.asarray(im)).reshape(8, x.shape[0], f.size, 4).transpose(1, 2, 0, 3)
    s = 1j * omega_sys[None, :, None, None]
    zdot, zddot = s * Z, s**2 * Z
    system = system_matrices(x, vehicle)
    stroke = np.einsum("dij,dfjk->dfik", system.stroke, Z)
    load = (np.einsum("dij,dfjk->dfik", system.load_z, Z) + np.einsum("dij,dfjk->dfik", system.load_v, zdot)
            + np.einsum("dij,dfjk->dfik", system.load_a, zddot))
    mean_lf = (load / system.static_load[:, None, :, None]).mean(axis=2)
    return TransferFunctions(f, Z, zdot, zddot, zddot[:, :, 0], stroke, load, mean_lf, discretisation)


# --------------------------------------------------------------------------------------------
# Batched objectives (numpy, modal)
# --------------------------------------------------------------------------------------------

def _output_rows(system: SystemMatrices, outputs: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Output rows y = R_z z + R_v ż + R_a z̈ for the requested outputs.

    Returns (R_z, R_v, R_a), each (D, r, 8), and the row slices of each named output.
    ``objectives``: seat acceleration, the four strokes, the mean load factor (6 rows);
    ``all`` adds every DOF displacement and acceleration and each wheel's load factor (25 rows);
    ``record`` (the records of :mod:`workbench.spectral`): every DOF displacement, velocity and
    acceleration, the strokes, the mean load factor and each wheel's (33 rows).
    """
    D = system.n_designs
    inv_g = 1.0 / system.static_load[:, :, None]  # (D, 4, 1)
    factor = (system.load_z * inv_g, system.load_v * inv_g, system.load_a * inv_g)  # F_di / G_i rows
    mean_factor = tuple(r.mean(axis=1, keepdims=True) for r in factor)
    zero = lambda n: np.zeros((D, n, 8))  # noqa: E731
    eye = np.broadcast_to(np.eye(8), (D, 8, 8))
    stroke = ("stroke", (system.stroke, zero(4), zero(4)))
    if outputs == "record":
        blocks = [("z", (eye, zero(8), zero(8))), ("zdot", (zero(8), eye, zero(8))), ("zddot", (zero(8), zero(8), eye)),
                  stroke, ("mean_load_factor", mean_factor), ("load_factor", factor)]
    else:
        seat = np.zeros((D, 1, 8))
        seat[:, 0, 0] = 1.0
        blocks = [("seat_acceleration", (zero(1), zero(1), seat)), stroke, ("mean_load_factor", mean_factor)]
    if outputs == "all":
        blocks += [("z", (eye, zero(8), zero(8))), ("zddot", (zero(8), zero(8), eye)), ("load_factor", factor)]
    slices, start = {}, 0
    for name, (rz, _, _) in blocks:
        slices[name] = slice(start, start + rz.shape[1])
        start += rz.shape[1]
    stack = [np.concatenate([b[1][k] for b in blocks], axis=1) for k in range(3)]
    return stack[0], stack[1], stack[2], slices


def _responses(system: SystemMatrices, lines: RoadLines, outputs: str) -> tuple[np.ndarray, dict]:
    """Output responses to the right and left tracks on every line, shape (D, r, 2·F), complex.

    The state response to the force P_c = (B_disp + iωB_vel) v_c of track c is, through the modal
    decomposition of A = [[0, I], [−M⁻¹K, −M⁻¹C]] = V Λ V⁻¹,

        x = V ξ,  ξ = diag(1/(iω_s − λ)) V⁻¹ [0; M⁻¹] P_c,   z = V_z ξ,  ż = V_v ξ,
        z̈ = V_v Λ ξ + M⁻¹ P_c

    (z̈ is the second block of A x + [0; M⁻¹]P; at the Nyquist line, where the Newmark warp sends
    ω_s to infinity, this stays well conditioned, unlike (iω_s)² z). An output row set then needs
    one product L ξ with L = R_z V_z + R_v V_v + R_a V_v Λ, plus the feedthrough R_a M⁻¹ P. The
    forces of both tracks on every line are P = [B_disp, B_vel] [v; iωv], with the basis [v; iωv]
    cached per road, so every step is a matrix product over the whole grid. A design whose eigenvector matrix is ill-conditioned (cond > 1e10) is solved
    line by line instead, with the same result.

    Columns are track-major: column c·F + k is track c (0 right, 1 left) on line k.
    ``outputs`` names a row set of :func:`_output_rows`.
    """
    D, F = system.n_designs, lines.f.size
    Minv = np.linalg.inv(system.M)
    zeros, eye = np.zeros((D, 8, 8)), np.broadcast_to(np.eye(8), (D, 8, 8))
    A = np.concatenate([np.concatenate([zeros, eye], -1),
                        np.concatenate([-Minv @ system.K, -Minv @ system.C], -1)], -2)
    lam, V = np.linalg.eig(A)
    cond = np.linalg.cond(V)
    Vinv = np.linalg.inv(V)
    Bt = Vinv[:, :, 8:] @ Minv  # V⁻¹ [0; M⁻¹], (D, 16, 8)
    B = np.concatenate([system.B_disp, system.B_vel], axis=-1)  # P = B [r; ṙ], (D, 8, 8)
    BtB = Bt @ B  # (D, 16, 8)
    q = np.empty((D, 16, 2 * F), dtype=complex)  # modal forces of each track on every line
    for c, (cols, basis_c) in enumerate(lines.track_bases):
        np.matmul(BtB[:, :, cols], basis_c, out=q[:, :, c * F:(c + 1) * F])
    q = q.reshape(D, 16, 2, F)
    g = np.empty((D, 16, F), dtype=complex)  # 1/(iω_s − λ), one complex reciprocal per element
    g.real[:] = -lam.real[:, :, None]
    np.subtract(lines.omega_sys[None, None, :], lam.imag[:, :, None], out=g.imag)
    np.reciprocal(g, out=g)
    q *= g[:, :, None, :]
    xi = q.reshape(D, 16, 2 * F)
    Rz, Rv, Ra, slices = _output_rows(system, outputs)
    L = Rz @ V[:, :8, :] + Rv @ V[:, 8:, :] + (Ra @ V[:, 8:, :]) * lam[:, None, :]
    Y = L @ xi
    # Feedthrough R_a M⁻¹ P: the road force acts on the wheels only, and only rows with an
    # acceleration term see it; each track drives four of the eight inputs. (Cast to complex:
    # a real @ complex product misses BLAS and is several times slower.)
    feed = ((Ra @ Minv)[:, :, 4:] @ B[:, 4:, :]).astype(complex)  # (D, r, 8)
    fed = np.flatnonzero(np.any(feed != 0, axis=(0, 2)))
    if fed.size:
        for c, (cols, basis_c) in enumerate(lines.track_bases):
            Y[:, fed, c * F:(c + 1) * F] += feed[:, fed][:, :, cols] @ basis_c
    for d in np.flatnonzero(~(cond < 1e10)):
        ws = lines.omega_sys[:, None, None]
        Kd = system.K[d][None] - ws**2 * system.M[d][None] + 1j * ws * system.C[d][None]
        Pd = (B[d] @ lines.force_basis).reshape(8, F, 2).transpose(1, 0, 2)  # (F, 8, 2), line-major basis
        z = np.linalg.solve(Kd, Pd)  # (F, 8, 2)
        zdot = 1j * ws * z
        zddot = Minv[d] @ (Pd - system.K[d] @ z - system.C[d] @ zdot)
        y = Rz[d] @ z + Rv[d] @ zdot + Ra[d] @ zddot  # (F, r, 2)
        Y[d] = y.transpose(1, 2, 0).reshape(-1, 2 * F)  # track-major
    return Y, slices


def _peak_estimates(m0: np.ndarray, m2: np.ndarray, duration: float, rate_factor: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Davenport peak per process and the smooth Poisson maximum over the last axis (4 wheels).

    Returns (davenport (..., 4), smooth (...), crossing_rate (..., 4)), in the unit of √m0.
    """
    sigma = np.sqrt(m0)
    nu = rate_factor * np.sqrt(m2 / m0) / (2 * np.pi)
    nT = np.maximum(nu * duration, np.e)  # Davenport's expansion needs νT > 1; floor at e
    a = np.sqrt(2 * np.log(nT))
    davenport = sigma * (a + EULER_GAMMA / a)
    sigma_ref = np.sqrt(np.mean(m0, axis=-1, keepdims=True))  # smooth scale of the u grid
    u = sigma_ref[..., None] * _SMOOTH_NODES  # (..., 1, n)
    rate = (nu[..., None] * np.exp(-u**2 / (2 * m0[..., None]))).sum(axis=-2)  # (..., n)
    integrand = 1.0 - np.exp(-duration * rate)
    du = sigma_ref[..., 0] * (_SMOOTH_NODES[1] - _SMOOTH_NODES[0])  # uniform trapezoid rule
    smooth = du * (integrand.sum(axis=-1) - 0.5 * (integrand[..., 0] + integrand[..., -1]))
    return davenport, smooth, nu


@dataclass(frozen=True)
class FrequencyEvaluation:
    """Stationary, noise-free frequency-domain estimates for D designs.

    Attributes
    ----------
    rms_z, rms_zdot, rms_zddot : ndarray, shape (D, 8), or None with ``outputs='objectives'``
    rms_stroke : ndarray, shape (D, 4), m
    rms_load_factor : ndarray, shape (D, 4); RMS of F_di/G_i (None with ``outputs='objectives'``)
    F1 : ndarray, shape (D,), m/s²
    F2 : ndarray, shape (D,)
    F3 : ndarray, shape (D,), mm; max over wheels of Davenport's expected peak
    F3_smooth : ndarray, shape (D,), mm; Poisson expected maximum over the four wheels
    peak_stroke : ndarray, shape (D, 4), mm; Davenport's expected peak per wheel
    crossing_rate : ndarray, shape (D, 4), Hz; zero up-crossing rate of each f_di (×2 for absolute)
    f : ndarray, shape (F,), Hz
    seat_acceleration_psd : ndarray, shape (D, F), (m/s²)²/Hz (one-sided, at the true line frequency),
        or None with ``outputs='objectives'``
    """

    designs: np.ndarray
    rms_z: np.ndarray
    rms_zdot: np.ndarray
    rms_zddot: np.ndarray
    rms_stroke: np.ndarray
    rms_load_factor: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    F3: np.ndarray
    F3_smooth: np.ndarray
    peak_stroke: np.ndarray
    crossing_rate: np.ndarray
    f: np.ndarray
    seat_acceleration_psd: np.ndarray
    road: Road
    vehicle: Vehicle
    discretisation: str
    stroke: str
    bounds: DesignBounds = PAPER_BOUNDS

    def objectives(self) -> np.ndarray:
        """(D, 3): F1 (m/s²), F2, F3 (mm)."""
        return np.stack([self.F1, self.F2, self.F3], axis=-1)

    def to_dict(self, index: int = 0) -> dict:
        """The ``workbench evaluate --method frequency --json`` object (same schema as the time method)."""
        def stat(value) -> dict | None:
            if value is None:
                return None
            value = np.asarray(value)[index]
            return {"mean": value.tolist(), "var": (np.zeros_like(value)).tolist()}

        design = Design.from_array(self.designs[index])
        return {
            "design": design.to_dict(),
            "method": "frequency",
            "discretisation": self.discretisation,
            "realizations": None,
            "seed": None,
            "stroke": self.stroke,
            "road": self.road.to_dict(),
            "objectives": {"F1": stat(self.F1), "F2": stat(self.F2), "F3": stat(self.F3),
                           "F3_smooth": stat(self.F3_smooth)},
            "rms": {"z": stat(self.rms_z), "zdot": stat(self.rms_zdot), "zddot": stat(self.rms_zddot),
                    "stroke": stat(self.rms_stroke), "load_factor": stat(self.rms_load_factor)},
            "peak_stroke_mm": dict(zip(CORNERS, self.peak_stroke[index].tolist())),
            "crossing_rate_hz": dict(zip(CORNERS, self.crossing_rate[index].tolist())),
            "out_of_bounds": list(design.out_of_bounds(self.bounds)),
            "units": {"F1": "m/s^2", "F2": "1", "F3": "mm", "z": "m (z3, z4: rad)",
                      "zdot": "m/s (rad/s)", "zddot": "m/s^2 (rad/s^2)", "stroke": "m"},
        }


def frequency_evaluate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                       vehicle: Vehicle | None = None, discretisation: Discretisation = "newmark",
                       stroke: StrokeMode = "signed", bounds: DesignBounds | None = None,
                       outputs: str = "all", chunk: int = 4) -> FrequencyEvaluation:
    """Frequency-domain RMS values and objectives of a batch of designs.

    Parameters
    ----------
    designs : Design, sequence of Design or array_like, shape (D, 6)
    road, vehicle : optional
        Defaults: the paper's.
    discretisation : {'newmark', 'exact'}
        'newmark' (default) equals the expected time-domain value at the road's Δt;
        'exact' is the continuous response.
    stroke : {'signed', 'absolute'}
    outputs : {'all', 'objectives'}
        'objectives' computes F1, F2, F3 and the stroke statistics only (about 3× less work,
        for optimisers and sweeps); the per-DOF RMS fields are then None.
    chunk : int
        Designs per batch (about 4 MB of work arrays per design on the paper's grid; small
        batches stay in cache).
    """
    road = road or Road()
    vehicle = vehicle or Vehicle()
    if stroke not in ("signed", "absolute"):
        raise InputError("stroke", stroke, "'signed' or 'absolute'")
    x = as_design_array(designs)
    lines = road_lines(road, vehicle, discretisation)
    if outputs not in ("all", "objectives"):
        raise InputError("outputs", outputs, "'all' or 'objectives'")
    system = system_matrices(x, vehicle)  # one CasADi call for the batch (per chunk it costs 3x more)
    with serial_blas():  # the same bits here and on a Dask worker
        parts = [_evaluate_block(system[i:i + chunk], lines, stroke, outputs) for i in range(0, x.shape[0], chunk)]
    fields = {k: None if parts[0][k] is None else np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}
    return FrequencyEvaluation(x, f=lines.f, road=road, vehicle=vehicle, discretisation=discretisation,
                               stroke=stroke, bounds=bounds or PAPER_BOUNDS, **fields)


def _evaluate_block(system: SystemMatrices, lines: RoadLines, stroke: StrokeMode, outputs: str) -> dict:
    x = system.designs
    Y, rows = _responses(system, lines, outputs)  # (D, r, 2·F)
    F, df = lines.f.size, lines.df
    G = np.concatenate([lines.G_right, lines.G_left])  # track PSD of each (track-major) column
    # Every total is Σ_columns |y|² w with a weight per column: one matrix-vector product each.
    w_ms = G * df  # mean square
    w_rate = G * np.tile(lines.omega_sys, 2) ** 2 * df  # mean square of the time derivative (ż = iω_s z)
    w_f1 = G * np.tile(lines.band_weight, 2) ** 2 * df  # Wk band weights (Eqs. 23-24)
    Y2 = Y.real**2 + Y.imag**2
    seat2 = Y2[:, rows["seat_acceleration"].start]
    S2 = Y2[:, rows["stroke"]]
    m0, m2 = S2 @ w_ms, S2 @ w_rate
    rate_factor = 2.0 if stroke == "absolute" else 1.0
    dav, smooth, nu = _peak_estimates(m0, m2, lines.duration, rate_factor)
    out = {
        "F1": np.sqrt(seat2 @ w_f1),
        "F2": np.sqrt(Y2[:, rows["mean_load_factor"].start] @ w_ms),
        "F3": 1000.0 * dav.max(axis=-1), "F3_smooth": 1000.0 * smooth, "peak_stroke": 1000.0 * dav,
        "crossing_rate": nu, "rms_stroke": np.sqrt(m0),
        "seat_acceleration_psd": None,
        "rms_z": None, "rms_zdot": None, "rms_zddot": None, "rms_load_factor": None,
    }
    if outputs == "all":  # per-line spectra and the RMS table; 'objectives' keeps a sweep's memory small
        out["seat_acceleration_psd"] = (seat2 * G).reshape(-1, 2, F).sum(axis=-2)
        Z2 = Y2[:, rows["z"]]
        out.update(rms_z=np.sqrt(Z2 @ w_ms), rms_zdot=np.sqrt(Z2 @ w_rate),
                   rms_zddot=np.sqrt(Y2[:, rows["zddot"]] @ w_ms),
                   rms_load_factor=np.sqrt(Y2[:, rows["load_factor"]] @ w_ms))
    for name in ("F1", "F2", "F3", "F3_smooth"):
        bad = ~np.isfinite(out[name])
        if bad.any():
            raise NumericalError(f"the frequency-domain {name} is NaN or Inf for design "
                                 f"{np.array2string(x[np.argmax(bad)], separator=', ')}")
    return out


# --------------------------------------------------------------------------------------------
# Differentiable objectives (CasADi), for NLP solvers
# --------------------------------------------------------------------------------------------

HUB = (1, 2, 3)  # body heave, pitch, roll: every element of the model joins one other DOF to these
LEAVES = (0, 4, 5, 6, 7)  # seat and wheels


def _check_arrow_structure(m) -> None:
    """The elimination below needs leaf DOFs coupled only to the hub (true of this model)."""
    total = m.K + m.C + m.M
    for r in LEAVES:
        for c in LEAVES:
            if r != c and not total[r, c].is_zero():
                raise NumericalError(f"DOFs z{r + 1} and z{c + 1} are coupled: the arrowhead elimination "
                                     "does not apply")


def _complex_solve_arrow(Ar, Ai, Pr, Pi):
    """Solve (Ar + i Ai) Z = Pr + i Pi (8×8, 2 right-hand sides) by eliminating the leaf DOFs.

    Each leaf i (seat, wheels) couples only to the hub (body): z_i = (p_i − a_ih z_h)/a_ii, and
    the hub solves its 3×3 Schur complement S z_h = p_h − Σ_i a_hi p_i / a_ii. Exact algebra; a_ii
    never vanishes because every element is damped (Im a_ii = ω c_ii > 0 for ω > 0, a_ii = k_ii > 0
    at ω = 0). Far fewer operations than a symbolic QR of the 16×16 real block form.
    """
    def cmul(ar, ai, br, bi):
        return ar * br - ai * bi, ar * bi + ai * br

    h = list(HUB)
    Sr, Si = Ar[h, h], Ai[h, h]
    rr, ri = Pr[h, :], Pi[h, :]
    inv = {}
    for i in LEAVES:
        den = Ar[i, i] ** 2 + Ai[i, i] ** 2
        ir, ii = Ar[i, i] / den, -Ai[i, i] / den  # 1 / a_ii
        inv[i] = (ir, ii)
        # column a_hi times 1/a_ii
        cr, ci = cmul(Ar[h, i], Ai[h, i], ir, ii)
        # S -= (a_hi / a_ii) a_ih
        tr, ti = cmul(ca.repmat(cr, 1, 3), ca.repmat(ci, 1, 3), ca.repmat(Ar[i, h], 3, 1), ca.repmat(Ai[i, h], 3, 1))
        Sr, Si = Sr - tr, Si - ti
        pr, pi = cmul(ca.repmat(cr, 1, Pr.shape[1]), ca.repmat(ci, 1, Pr.shape[1]),
                      ca.repmat(Pr[i, :], 3, 1), ca.repmat(Pi[i, :], 3, 1))
        rr, ri = rr - pr, ri - pi
    # Hub: 3×3 complex system in the real block form (6×6), small enough for a dense solve.
    zh = ca.solve(ca.blockcat([[Sr, -Si], [Si, Sr]]), ca.vertcat(rr, ri))
    zhr, zhi = zh[:3, :], zh[3:, :]
    Zr = [None] * 8
    Zi = [None] * 8
    for j, k in enumerate(h):
        Zr[k], Zi[k] = zhr[j, :], zhi[j, :]
    for i in LEAVES:
        ar, ai = Ar[i, h], Ai[i, h]  # (1, 3)
        sr = Pr[i, :] - (ar @ zhr - ai @ zhi)
        si = Pi[i, :] - (ar @ zhi + ai @ zhr)
        Zr[i], Zi[i] = cmul(inv[i][0], inv[i][1], sr, si)
    return ca.vertcat(*Zr), ca.vertcat(*Zi)


def compiler_available() -> bool:
    """Whether a C compiler for CasADi's JIT is on PATH (gcc or cc)."""
    import shutil
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


@functools.cache
def _jit_directory() -> str:
    """A private folder for the JIT's C files and shared objects, removed when the process exits."""
    import atexit
    import shutil
    import tempfile
    path = tempfile.mkdtemp(prefix="workbench-jit-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


@functools.cache
def _casadi_line_compiled(jit: bool) -> ca.Function:
    """:func:`_casadi_line`, compiled to C by CasADi's JIT (with its derivatives) when ``jit``."""
    line = _casadi_line()
    if not jit:
        return line
    base = {"jit": True, "compiler": "shell", "jit_temp_suffix": True, "jit_name": "workbench_line", "jit_cleanup": False,
            "jit_options": {"flags": ["-O2"], "directory": _jit_directory(), "verbose": False,
                                "cleanup": False}}
    xin = line.sx_in()
    return ca.Function("workbench_line", xin, [line(*xin)], {**base, "der_options": base})


@functools.cache
def _casadi_line() -> ca.Function:
    """Per-line contributions, before the Δf factor: [W²·S_seat, S_F2, S_stroke (4), S_stroke_rate (4)]."""
    m = symbolic_model()
    w, ws = ca.SX.sym("omega"), ca.SX.sym("omega_sys")
    Gr, Gl, c, sn, W = ca.SX.sym("G_right"), ca.SX.sym("G_left"), ca.SX.sym("cos_wT"), ca.SX.sym("sin_wT"), ca.SX.sym("W")
    D = m.K - ws**2 * m.M
    # Force of each track, P = (B_disp + iωB_vel) v, with e^{-iωT} = c − i sn on the delayed wheel.
    v_re = ca.horzcat(ca.vertcat(1, 0, 0, c), ca.vertcat(0, 1, c, 0))
    v_im = ca.horzcat(ca.vertcat(0, 0, 0, -sn), ca.vertcat(0, 0, -sn, 0))
    P_re = m.B_disp @ v_re - w * m.B_vel @ v_im
    P_im = m.B_disp @ v_im + w * m.B_vel @ v_re
    _check_arrow_structure(m)
    Zr, Zi = _complex_solve_arrow(D, ws * m.C, P_re, P_im)  # (8, 2) each: Re and Im of Z per track
    Vr, Vi = -ws * Zi, ws * Zr  # ż = iω_s z
    Minv = ca.inv(m.M)  # diagonal
    Ar = Minv @ (P_re - m.K @ Zr - m.C @ Vr)  # z̈ from equilibrium (well conditioned at Nyquist)
    Ai = Minv @ (P_im - m.K @ Zi - m.C @ Vi)
    G = ca.horzcat(Gr, Gl)  # (1, 2)

    def power(yr, yi):  # track-PSD-weighted |y|² per output row
        return (yr**2 + yi**2) @ G.T

    seat = power(Ar[0, :], Ai[0, :])
    inv_g = 0.25 / m.static_load  # mean load factor: (1/4) Σ F_di / G_i
    Fr = m.load_z @ Zr + m.load_v @ Vr + m.load_a @ Ar
    Fi = m.load_z @ Zi + m.load_v @ Vi + m.load_a @ Ai
    S_f2 = power(inv_g.T @ Fr, inv_g.T @ Fi)
    S_stroke = power(m.stroke @ Zr, m.stroke @ Zi)
    S_stroke_rate = power(m.stroke @ Vr, m.stroke @ Vi)
    out = ca.vertcat(W**2 * seat, S_f2, S_stroke, S_stroke_rate)
    return ca.Function("line", [m.x, m.p, w, ws, Gr, Gl, c, sn, W], [out])


def casadi_objectives(road: Road | None = None, vehicle: Vehicle | None = None, *,
                      discretisation: Discretisation = "newmark", stroke: StrokeMode = "signed",
                      jit: bool | None = None) -> ca.Function:
    """CasADi function ``x -> [F1, F2, F3_smooth, F3]`` of the frequency-domain objectives.

    Exact derivatives by algorithmic differentiation (``F3`` — Davenport's maximum over the
    wheels — is only piecewise smooth; NLP solvers should use ``F3_smooth``). Same lines, weights
    and formulas as :func:`frequency_evaluate`. The per-line function is compiled by CasADi's JIT
    when a C compiler is available (``jit=None``): about 10× faster evaluations and gradients,
    after a compilation of about half a second. Built functions are cached per road and vehicle.
    """
    if jit is None:
        jit = compiler_available()
    return _casadi_objectives(road or Road(), vehicle or Vehicle(), discretisation, stroke, bool(jit))


@functools.lru_cache(maxsize=16)
def _casadi_objectives(road: Road, vehicle: Vehicle, discretisation: str, stroke: str, jit: bool) -> ca.Function:
    if stroke not in ("signed", "absolute"):
        raise InputError("stroke", stroke, "'signed' or 'absolute'")
    lines = road_lines(road, vehicle, discretisation)
    F = lines.f.size
    line = _casadi_line_compiled(jit).map(F, "serial")
    data = [ca.DM(a).T for a in (lines.omega, lines.omega_sys, lines.G_right, lines.G_left,
                                 lines.delay_phase.real, -lines.delay_phase.imag, lines.band_weight)]
    x = ca.MX.sym("x", 6)
    contrib = line(x, ca.DM(vehicle.to_array()), *data)  # (10, F)
    sums = ca.sum2(contrib) * lines.df
    F1 = ca.sqrt(sums[0])
    F2 = ca.sqrt(sums[1])
    m0, m2 = sums[2:6], sums[6:10]
    rate_factor = 2.0 if stroke == "absolute" else 1.0
    nu = rate_factor * ca.sqrt(m2 / m0) / (2 * np.pi)
    T = lines.duration
    nT = ca.fmax(nu * T, np.e)
    a = ca.sqrt(2 * ca.log(nT))
    dav = ca.sqrt(m0) * (a + EULER_GAMMA / a)
    sigma_ref = ca.sqrt(ca.sum1(m0) / 4)
    nodes = ca.DM(_SMOOTH_NODES).T  # (1, n)
    u = sigma_ref * nodes
    rate = ca.DM.zeros(1, nodes.numel())
    for i in range(4):
        rate = rate + nu[i] * ca.exp(-(u**2) / (2 * m0[i]))
    integrand = 1 - ca.exp(-T * rate)
    du = sigma_ref * float(_SMOOTH_NODES[1] - _SMOOTH_NODES[0])
    smooth = du * (ca.sum2(integrand) - 0.5 * (integrand[0] + integrand[-1]))
    F3 = ca.mmax(dav)
    return ca.Function("objectives", [x], [ca.vertcat(F1, F2, 1000 * smooth, 1000 * F3)], ["x"], ["F"])


__all__ = [
    "DESIGN_NAMES", "FrequencyEvaluation", "OBJECTIVES", "RoadLines", "TransferFunctions", "alias_frequency",
    "casadi_objectives", "casadi_transfer_function", "check_frequencies", "frequency_evaluate", "road_lines",
    "transfer_functions", "warped_omega",
]
