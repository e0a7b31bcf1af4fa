"""Differentiable frequency-domain objectives for NLP solvers (CasADi), with exact derivatives.

``casadi_objectives(road, vehicle)`` is a CasADi function x -> [F1, F2, F3_smooth, F3] built from
the same symbolic model, road lines, band weights and objective definitions as
:func:`workbench.frequency.frequency_evaluate` (and tested equal to it). Two things make it cheap
enough for Ipopt:

* the complex response on each line is solved by eliminating the seat and the wheels, which
  couple only to the body (an arrowhead matrix), leaving a 3×3 complex system per line; this
  cut the expression graph from 9.6k to 2.8k instructions;
* the per-line function is JIT-compiled to C by CasADi when a C compiler is on PATH, with its
  derivatives, in a private temporary folder removed at exit.
"""

from __future__ import annotations

import functools
import shutil

import casadi as ca
import numpy as np

from workbench.errors import InputError, NumericalError
from workbench.objectives import peak_estimates, road_holding_absolute_gaussian, stroke_objective
from workbench.settings import Conventions
from workbench.road import Road
from workbench.transfer import Discretisation, road_lines
from workbench.model import check_linear, symbolic_model
from workbench.vehicle import Vehicle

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
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


@functools.cache
def _jit_directory() -> str:
    """A private folder for the JIT's C files and shared objects, removed when the process exits."""
    import atexit
    import tempfile
    path = tempfile.mkdtemp(prefix="workbench-jit-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


@functools.cache
def _casadi_line_compiled(jit: bool, absolute_f2: bool = False, equivalent: bool = False) -> ca.Function:
    """:func:`_casadi_line`, compiled to C by CasADi's JIT (with its derivatives) when ``jit``."""
    line = _casadi_line(absolute_f2, equivalent)
    if not jit:
        return line
    name = "workbench_line" + ("_absolute" if absolute_f2 else "") + ("_equivalent" if equivalent else "")
    base = {"jit": True, "compiler": "shell", "jit_temp_suffix": True, "jit_name": name, "jit_cleanup": False,
            "jit_options": {"flags": ["-O2"], "directory": _jit_directory(), "verbose": False,
                                "cleanup": False}}
    xin = line.sx_in()
    return ca.Function(name, xin, [line(*xin)], {**base, "der_options": base})


#: The (i, j), i <= j, load-factor cross-spectra of the absolute-convention F2, in line-output order.
_PAIRS = [(i, j) for i in range(4) for j in range(i, 4)]


@functools.cache
def _casadi_line(absolute_f2: bool = False, equivalent: bool = False) -> ca.Function:
    """Per-line contributions, before the Δf factor: [W²·S_seat, S_F2, S_stroke (4), S_stroke_rate (4)],
    and for F2's absolute convention (``absolute_f2``) the ten cross-spectra Re S_ij of the wheels' load factors.

    ``equivalent``: two more inputs after (x, p), the changes dk, dc (4 each) of each corner's spring
    and damper (the equivalent-linear car: k_eq = k + dk, c_eq = c + dc), which also scale the
    corners' dynamic wheel loads (Eqs. 26-29 with k_eq, c_eq)."""
    m = symbolic_model()
    w, ws = ca.SX.sym("omega"), ca.SX.sym("omega_sys")
    Gr, Gl, c, sn, W = ca.SX.sym("G_right"), ca.SX.sym("G_left"), ca.SX.sym("cos_wT"), ca.SX.sym("sin_wT"), ca.SX.sym("W")
    K, C, mean_factor_z, mean_factor_v = m.K, m.C, m.mean_factor_z, m.mean_factor_v
    extra = []
    if equivalent:
        dk, dc = ca.SX.sym("dk", 4), ca.SX.sym("dc", 4)
        extra = [dk, dc]
        for i in range(4):
            s_i = m.stroke[i, :]
            K = K + dk[i] * (s_i.T @ s_i)
            C = C + dc[i] * (s_i.T @ s_i)
            # F_di = k (z_w − z_corner) + ... = −k s_i z + ...: a changed element changes its load row
            mean_factor_z = mean_factor_z - dk[i] * s_i / (4 * m.static_load[i])
            mean_factor_v = mean_factor_v - dc[i] * s_i / (4 * m.static_load[i])
    D = K - ws**2 * m.M
    # Force of each track, P = (B_disp + iωB_vel) v, with e^{-iωT} = c − i sn on the delayed wheel.
    v_re = ca.horzcat(ca.vertcat(1, 0, 0, c), ca.vertcat(0, 1, c, 0))
    v_im = ca.horzcat(ca.vertcat(0, 0, 0, -sn), ca.vertcat(0, 0, -sn, 0))
    P_re = m.B_disp @ v_re - w * m.B_vel @ v_im
    P_im = m.B_disp @ v_im + w * m.B_vel @ v_re
    _check_arrow_structure(m)  # the corner elements add to the same pattern
    Zr, Zi = _complex_solve_arrow(D, ws * C, P_re, P_im)  # (8, 2) each: Re and Im of Z per track
    Vr, Vi = -ws * Zi, ws * Zr  # ż = iω_s z
    Minv = ca.inv(m.M)  # diagonal
    Ar = Minv @ (P_re - K @ Zr - C @ Vr)  # z̈ from equilibrium (well conditioned at Nyquist)
    Ai = Minv @ (P_im - K @ Zi - C @ Vi)
    G = ca.horzcat(Gr, Gl)  # (1, 2)

    def power(yr, yi):  # track-PSD-weighted |y|² per output row
        return (yr**2 + yi**2) @ G.T

    seat = power(Ar[0, :], Ai[0, :])
    # The model's four-wheel mean load factor (the signal of F2)
    Fr = mean_factor_z @ Zr + mean_factor_v @ Vr + m.mean_factor_a @ Ar
    Fi = mean_factor_z @ Zi + mean_factor_v @ Vi + m.mean_factor_a @ Ai
    S_f2 = power(Fr, Fi)
    S_stroke = power(m.stroke @ Zr, m.stroke @ Zi)
    S_stroke_rate = power(m.stroke @ Vr, m.stroke @ Vi)
    out = ca.vertcat(W**2 * seat, S_f2, S_stroke, S_stroke_rate)
    if absolute_f2:
        Lr = m.factor_z @ Zr + m.factor_v @ Vr + m.factor_a @ Ar  # (4, 2): each wheel's F_di/G_i per track
        Li = m.factor_z @ Zi + m.factor_v @ Vi + m.factor_a @ Ai
        out = ca.vertcat(out, *[(Lr[i, :] * Lr[j, :] + Li[i, :] * Li[j, :]) @ G.T for i, j in _PAIRS])
    return ca.Function("line", [m.x, m.p, *extra, w, ws, Gr, Gl, c, sn, W], [out])


def casadi_objectives(road: Road | None = None, vehicle: Vehicle | None = None, *,
                      discretisation: Discretisation = "newmark", conventions: Conventions = Conventions(),
                      jit: bool | None = None) -> ca.Function:
    """CasADi function ``x -> [F1, F2, F3_smooth, F3]`` of the frequency-domain objectives.

    Exact derivatives by algorithmic differentiation (``F3`` — Davenport's maximum over the
    wheels — is only piecewise smooth; NLP solvers should use ``F3_smooth``). Same lines, weights
    and formulas as :func:`frequency_evaluate`. The per-line function is compiled by CasADi's JIT
    when a C compiler is available (``jit=None``), for faster evaluations and gradients after a
    compilation of a fraction of a second. Built functions are cached per road and vehicle.
    F2 and F3 are in the ``conventions`` (:class:`workbench.settings.Conventions`; F2's absolute one
    is its exact Gaussian value, as :func:`frequency_evaluate`).
    """
    if jit is None:
        jit = compiler_available()
    road = (road or Road()).require_analytic_velocity()
    vehicle = check_linear(vehicle or Vehicle(), "the CasADi frequency-domain objectives")
    return _casadi_objectives(road, vehicle, discretisation, conventions.absolute_f3, bool(jit),
                              conventions.absolute_f2)


@functools.lru_cache(maxsize=16)
def _casadi_objectives(road: Road, vehicle: Vehicle, discretisation: str, absolute_f3: bool, jit: bool,
                       absolute_f2: bool) -> ca.Function:
    lines = road_lines(road, vehicle, discretisation)
    F = lines.f.size
    line = _casadi_line_compiled(jit, absolute_f2).map(F, "serial")
    data = [ca.DM(a).T for a in (lines.omega, lines.omega_sys, lines.G_right, lines.G_left,
                                 lines.delay_phase.real, -lines.delay_phase.imag, lines.band_weight)]
    x = ca.MX.sym("x", 6)
    contrib = line(x, ca.DM(vehicle.to_array()), *data)  # (10, F)
    sums = ca.sum2(contrib) * lines.df
    F1 = ca.sqrt(sums[0])
    F2 = ca.sqrt(sums[1])
    if absolute_f2:
        cov = ca.MX(4, 4)
        for k, (i, j) in enumerate(_PAIRS):
            cov[i, j] = sums[10 + k]
            cov[j, i] = sums[10 + k]
        F2 = road_holding_absolute_gaussian(cov)
    m0, m2 = sums[2:6], sums[6:10]
    dav, smooth, _ = peak_estimates(m0, m2, lines.duration, absolute=absolute_f3)
    F3 = stroke_objective(dav)
    return ca.Function("objectives", [x], [ca.vertcat(F1, F2, 1000 * smooth, F3)], ["x"], ["F"])


#: Scale of the mean DOF positions among the NLP's variables (m): the settled body is millimetres
#: to centimetres, so μ / MEAN_SCALE is of order one.
MEAN_SCALE = 0.01


def casadi_equivalent_objectives(road: Road | None = None, vehicle: Vehicle | None = None, *,
                                 variables: tuple[str, ...] = (), discretisation: Discretisation = "newmark",
                                 conventions: Conventions = Conventions(), jit: bool | None = None) -> ca.Function:
    """The equivalent-linear car's frequency-domain objectives as a CasADi function, for Ipopt.

    ``(x, a, b, m) -> (F, R)``: x the design vector (the six, then the element fields named in
    ``variables``, in that order); a = k_eq/k and b = c_eq/c per corner (4 each) and m = μ/MEAN_SCALE
    the mean DOF positions (8): the state of the equivalent linearization (:mod:`workbench.equivalent`).
    F = [F1, F2, F3_smooth, F3] as :func:`workbench.frequency.frequency_evaluate` computes them for the
    nonlinear vehicle; R (16) the residuals of the fixed point (a − E[∂F/∂f]/k, b − E[∂F/∂ḟ]/c) and of
    the mean equation (forces over the mean static wheel load). Where R = 0, F is the equivalent-linear
    estimate, and an NLP that keeps R = 0 as equality constraints has exact derivatives of it through
    the fixed point (the implicit function theorem, by Ipopt's Newton steps). F3 is in the ``conventions``'
    stroke convention; F2 in the signed one only (:meth:`Conventions.require_zero_mean_f2`).
    """
    from workbench.equivalent import _CasadiOps, gaussian_element
    from workbench.curves import CURVE_FIELDS
    from workbench.vehicle import ELEMENT_FIELDS, ELEMENT_PARAMETERS
    conventions.require_zero_mean_f2("the equivalent-linear objectives of a nonlinear car (Ipopt refinement)")
    if jit is None:
        jit = compiler_available()
    road = (road or Road()).require_analytic_velocity()
    vehicle = vehicle or Vehicle()
    for name in variables:
        if name not in ELEMENT_FIELDS or name == "tyre_contact" or name in CURVE_FIELDS:
            raise InputError("design variable", name, "an element field of the vehicle for the equivalent-linear "
                             "objectives (damper_ratio, damper_knee_velocity, damper_knee_slope, the stops' gaps and "
                             "stiffnesses)")
    lines = road_lines(road, vehicle.linear_part(), discretisation)
    F = lines.f.size
    line = _casadi_line_compiled(bool(jit), False, True).map(F, "serial")
    data = [ca.DM(a).T for a in (lines.omega, lines.omega_sys, lines.G_right, lines.G_left,
                                 lines.delay_phase.real, -lines.delay_phase.imag, lines.band_weight)]
    n = 6 + len(variables)
    x, a, b, mm = ca.MX.sym("x", n), ca.MX.sym("a", 4), ca.MX.sym("b", 4), ca.MX.sym("m", 8)
    xd, p = x[:6], ca.DM(vehicle.to_array())
    k = ca.vertcat(xd[2], xd[2], xd[4], xd[4])
    c = ca.vertcat(xd[3], xd[3], xd[5], xd[5])
    sums = ca.sum2(line(xd, p, (a - 1) * k, (b - 1) * c, *data)) * lines.df
    m0, m2 = sums[2:6], sums[6:10]
    values = vehicle.element_array()
    q = [x[6 + variables.index(name)] if name in variables else float(values[j])
         for j, name in enumerate(ELEMENT_PARAMETERS[:8])]
    if not vehicle.is_linear:  # the measured curves: numbers, one a corner
        corners = vehicle.corner_parameters()
        q += [ca.DM(corners[:, j]) for j in range(8, corners.shape[1])]
    present = (vehicle.damper_knee_velocity is not None, vehicle.bump_gap is not None, vehicle.rebound_gap is not None)
    model = symbolic_model()
    outputs = model.outputs(xd, p)
    S, G = outputs[0], outputs[4]  # stroke rows (4×8), static loads (4×1)
    mu = MEAN_SCALE * mm
    mu_f = S @ mu
    mean_F, k_new, c_new, _, _ = gaussian_element(mu_f, ca.sqrt(m0), ca.sqrt(m2), k, c, q, present, _CasadiOps)
    # The mean equation K₀ μ + Σ sᵢᵀ E[Fᵢ] + W μ = 0, with K₀ + W the model's K without the suspension springs
    K_rest = model.matrices(xd, p)[2]
    for i in range(4):
        K_rest = K_rest - k[i] * (S[i, :].T @ S[i, :])
    G_scale = float(np.mean(np.array(model.outputs(ca.DM.ones(6), p)[4])))  # static loads: design-independent
    residual = ca.vertcat(a - k_new / k, b - c_new / c, (K_rest @ mu + S.T @ mean_F) / G_scale)
    mean_lf = -vehicle.tyre_stiffness * mu[4:] / G  # the road's mean is zero
    F1 = ca.sqrt(sums[0])
    F2 = ca.sqrt(sums[1] + (ca.sum1(mean_lf) / 4) ** 2)
    dav, smooth, _ = peak_estimates(m0, m2, lines.duration, absolute=conventions.absolute_f3, mean=mu_f)
    F3 = stroke_objective(dav)
    return ca.Function("equivalent_objectives", [x, a, b, mm], [ca.vertcat(F1, F2, 1000 * smooth, F3), residual],
                       ["x", "a", "b", "m"], ["F", "R"])

