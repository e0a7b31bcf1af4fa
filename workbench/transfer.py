"""Transfer functions of the CasADi model on the road's harmonic lines: the engines' shared core.

The harmonic road of :mod:`workbench.road` has, on its line grid f_k, two independent inputs:
the right track with PSD G_d(f_k), seen by FR and, delayed by T, by RR; and the left track with
PSD γ G_d(f_k), seen by FL and RL. The 4×4 input cross-spectral matrix is therefore

    S_u(f) = G_d(f) v_r v_rᴴ + γ(f) G_d(f) v_l v_lᴴ,
    v_r = [1, 0, 0, e^{-iωT}],  v_l = [0, 1, e^{-iωT}, 0]                (inputs FR, FL, RL, RR)

Two discretisations:

* ``exact``: the continuous response, Z(ω) = (K − ω²M + iωC)^{-1} (B_disp + iω B_vel) R(ω).
* ``newmark``: the response of the Newmark recurrence at Δt. Average-acceleration Newmark is
  the trapezoidal rule on (z, ż), whose frequency response is the continuous one evaluated at
  the warped frequency ω' = (2/Δt) tan(ωΔt/2) (the bilinear map), with the force still at the
  true ω (the road velocity is the analytic derivative) and ż = iω'Z, z̈ = (iω')²Z. Lines above
  the Nyquist frequency alias exactly as in the sampled record, and the comfort bands see them
  at their alias frequency.

:func:`road_lines` holds the lines of a road for one discretisation; :func:`responses` gives
the response of a named set of output rows (:func:`output_rows`) to each track on every line,
batched over designs. The frequency-domain estimates (:mod:`workbench.frequency`) and the
periodic time-domain engine (:mod:`workbench.periodic`) are both built on it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal, Sequence

import casadi as ca
import numpy as np

from workbench.comfort import band_weight
from workbench.errors import InputError
from workbench.newmark import DISCRETISATIONS
from workbench.road import Road
from workbench.model import SystemMatrices, symbolic_model, system_matrices
from workbench.vehicle import Design, Vehicle, as_design_array

Discretisation = Literal["newmark", "exact"]
#: Designs per batch of the transfer-function products (about 4 MB of work arrays per design on
#: the paper's grid; small batches stay in cache). Parallel chunks are multiples of it, so that a
#: design is computed in the same batch composition serially and on a cluster.
DESIGN_BATCH = 4


def check_discretisation(discretisation: str) -> str:
    """Return ``discretisation`` if known, else raise :class:`InputError` naming it."""
    if discretisation not in DISCRETISATIONS:
        raise InputError("discretisation", discretisation, "'newmark' or 'exact'")
    return discretisation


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


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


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
    discretisation : {'newmark', 'exact'}

    Every array is read-only: instances are cached and shared (:func:`road_lines`).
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

    def __post_init__(self) -> None:
        for name in ("f", "omega", "omega_sys", "G_right", "G_left", "delay_phase", "band_weight"):
            getattr(self, name).setflags(write=False)

    @functools.cached_property
    def input_vectors_flat(self) -> np.ndarray:
        """:meth:`input_vectors` as (4, F·2), columns line-major (column 2k + c: line k, track c)."""
        return _read_only(self.input_vectors().transpose(1, 0, 2).reshape(4, self.f.size * 2))

    @functools.cached_property
    def force_basis(self) -> np.ndarray:
        """[v; iωv], shape (8, F·2): P_c = [B_disp, B_vel] @ force_basis for both tracks on every line."""
        return _read_only(np.concatenate([self.input_vectors_flat, 1j * np.repeat(self.omega, 2) * self.input_vectors_flat]))

    @functools.cached_property
    def track_bases(self) -> tuple[tuple[list[int], np.ndarray], tuple[list[int], np.ndarray]]:
        """Per track, the four rows of [r; ṙ] it drives and their basis on the lines, (4, F).

        Right track: r_FR = 1, r_RR = e^{-iωT} and their velocities iω·(...); left track: FL, RL.
        """
        e, iw = self.delay_phase, 1j * self.omega
        one = np.ones_like(e)
        basis = _read_only(np.stack([one, e, iw, iw * e]))
        return (([0, 3, 4, 7], basis), ([1, 2, 5, 6], basis))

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


@functools.lru_cache(maxsize=64)
def road_lines(road: Road, vehicle: Vehicle, discretisation: Discretisation = "newmark") -> RoadLines:
    """The road's harmonic lines for a frequency analysis with the given discretisation (cached,
    read-only)."""
    check_discretisation(discretisation)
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
                     band_weight(band_f), road.df, road.duration, discretisation)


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
    analyses use :func:`responses`.
    """
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    f = check_frequencies(f)
    check_discretisation(discretisation)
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
    def rows(Rz, Rv, Ra):
        return (np.einsum("dij,dfjk->dfik", Rz, Z) + np.einsum("dij,dfjk->dfik", Rv, zdot)
                + np.einsum("dij,dfjk->dfik", Ra, zddot))
    load = rows(system.load_z, system.load_v, system.load_a)
    mean_lf = rows(system.mean_factor_z, system.mean_factor_v, system.mean_factor_a)[:, :, 0]
    return TransferFunctions(f, Z, zdot, zddot, zddot[:, :, 0], stroke, load, mean_lf, discretisation)


@dataclass(frozen=True)
class OutputRows:
    """Output rows y = R_z z + R_v ż + R_a z̈ of a named set of outputs.

    Attributes
    ----------
    z, v, a : ndarray, shape (D, r, 8); R_z, R_v, R_a
    slices : dict of str to slice; the rows of each named output (``"seat_acceleration"``,
        ``"z"``, ``"zdot"``, ``"zddot"``, ``"stroke"``, ``"mean_load_factor"``, ``"wheel_load_factor"``)
    """

    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    slices: dict


def output_rows(system: SystemMatrices, outputs: str) -> OutputRows:
    """Output rows y = R_z z + R_v ż + R_a z̈ for the requested outputs.

    ``objectives``: seat acceleration, the four strokes, the mean load factor (6 rows);
    ``all`` adds every DOF displacement and acceleration and each wheel's load factor (25 rows);
    ``record`` (the records of :mod:`workbench.periodic`): every DOF displacement, velocity and
    acceleration, the strokes, the mean load factor and each wheel's (33 rows, in this order);
    ``state``: every DOF displacement and velocity (16 rows).
    """
    if outputs not in ("objectives", "all", "record", "state"):
        raise InputError("outputs", outputs, "'objectives', 'all', 'record' or 'state'")
    D = system.n_designs
    factor = (system.factor_z, system.factor_v, system.factor_a)  # F_di / G_i rows
    mean_factor = (system.mean_factor_z, system.mean_factor_v, system.mean_factor_a)
    zero = lambda n: np.zeros((D, n, 8))  # noqa: E731
    eye = np.broadcast_to(np.eye(8), (D, 8, 8))
    stroke = ("stroke", (system.stroke, zero(4), zero(4)))
    if outputs == "state":
        blocks = [("z", (eye, zero(8), zero(8))), ("zdot", (zero(8), eye, zero(8)))]
    elif outputs == "record":
        blocks = [("z", (eye, zero(8), zero(8))), ("zdot", (zero(8), eye, zero(8))), ("zddot", (zero(8), zero(8), eye)),
                  stroke, ("mean_load_factor", mean_factor), ("wheel_load_factor", factor)]
    else:
        seat = np.zeros((D, 1, 8))
        seat[:, 0, 0] = 1.0
        blocks = [("seat_acceleration", (zero(1), zero(1), seat)), stroke, ("mean_load_factor", mean_factor)]
    if outputs == "all":
        blocks += [("z", (eye, zero(8), zero(8))), ("zddot", (zero(8), zero(8), eye)), ("wheel_load_factor", factor)]
    slices, start = {}, 0
    for name, (rz, _, _) in blocks:
        slices[name] = slice(start, start + rz.shape[1])
        start += rz.shape[1]
    stack = [np.concatenate([b[1][k] for b in blocks], axis=1) for k in range(3)]
    return OutputRows(stack[0], stack[1], stack[2], slices)


def responses(system: SystemMatrices, lines: RoadLines, outputs: str,
              road_factor: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, slice]]:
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
    ``outputs`` names a row set of :func:`output_rows`; the returned dict maps each output
    name to its rows. ``road_factor`` (D, 4, 4): a direct share of the road heights in the load factors
    (a closed loop's feedforward, :func:`workbench.lqr.closed_loop`), added to their rows.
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
    rows = output_rows(system, outputs)
    Rz, Rv, Ra, slices = rows.z, rows.v, rows.a, rows.slices
    L = Rz @ V[:, :8, :] + Rv @ V[:, 8:, :] + (Ra @ V[:, 8:, :]) * lam[:, None, :]
    Y = L @ xi
    # Feedthrough R_a M⁻¹ P: only rows with an acceleration term see it; each track drives four of the
    # eight inputs. (Cast to complex: a real @ complex product does not reach BLAS.)
    feed = ((Ra @ Minv) @ B).astype(complex)  # (D, r, 8)
    if road_factor is not None:  # the load factors' direct share of the road heights
        for name, rows_r in (("wheel_load_factor", road_factor), ("mean_load_factor", road_factor.mean(axis=1,
                                                                                                      keepdims=True))):
            if name in slices:
                feed[:, slices[name], :4] += rows_r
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
        if road_factor is not None:
            y += (feed[d] - (Ra[d] @ Minv[d] @ B[d])) @ lines.force_basis.reshape(8, F, 2).transpose(1, 0, 2)
        Y[d] = y.transpose(1, 2, 0).reshape(-1, 2 * F)  # track-major
    return Y, slices
