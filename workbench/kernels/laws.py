"""The element laws in the kernels: the suspension element (spring, asymmetric digressive damper, bump
and rebound stops) and the tyre (clipped at −G for a unilateral tyre), each with its exact tangent,
and the corner strokes f_di = s_i z. Transcriptions of :func:`workbench.elements.element_laws` (the
CasADi definitions); ``tests/test_nonlinear.py`` checks forces and tangents to 1e-12 on a grid of states.
"""

from __future__ import annotations

from workbench._numba import numba


@numba.njit(cache=True, inline="always")
def suspension_force(f, v, k, c, q):
    """The suspension element law (a transcription of ``element_laws().suspension``): F, dF/df, dF/dv."""
    r, v_k, p, g_b, k_b, k_b3, g_r, k_r = q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]
    c_v = 2.0 * r * c / (1.0 + r) if v > 0.0 else 2.0 * c / (1.0 + r)
    speed = abs(v)
    if speed > v_k:
        sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        damper = c_v * sgn * (v_k + p * (speed - v_k))
        dv = c_v * p
    else:
        damper = c_v * v
        dv = c_v
    F = k * f + damper
    df = k
    e_b = -f - g_b
    if e_b > 0.0:
        F -= k_b * e_b + k_b3 * e_b ** 3
        df += k_b + 3.0 * k_b3 * e_b ** 2
    e_r = f - g_r
    if e_r > 0.0:
        F += k_r * e_r
        df += k_r
    return F, df, dv


@numba.njit(cache=True, inline="always")
def tyre_force(delta, delta_dot, k_t, c_t, G, unilateral):
    """The tyre law (a transcription of ``element_laws().tyre``): T, dT/dδ, dT/dδ̇."""
    linear = k_t * delta + c_t * delta_dot
    if unilateral > 0.0 and linear < -G:
        return -G, 0.0, 0.0
    return linear, k_t, c_t


@numba.njit(cache=True, inline="always")
def stroke_rows(S, d, Sh, sw):
    """The stroke rows of design d split as :func:`corner_stroke` reads them, into Sh (4 × 4) and sw (4):
    Sh[i] on DOFs 0-3 and sw[i] on corner i's wheel 4 + i."""
    for i in range(4):
        for m in range(4):
            Sh[i, m] = S[d, i, m]
        sw[i] = S[d, i, 4 + i]


@numba.njit(cache=True, inline="always")
def corner_stroke(z, v, Sh, sw, i):
    """Stroke f_d and stroke rate of corner i: its row Sh[i] on DOFs 0-3 and sw[i] on wheel 4 + i."""
    f = sw[i] * z[4 + i]
    fd = sw[i] * v[4 + i]
    for m in range(4):
        f += Sh[i, m] * z[m]
        fd += Sh[i, m] * v[m]
    return f, fd


@numba.njit(cache=True, inline="always")
def branch_code(f, fd, q, lifted):
    """The branch of corner i's element laws at stroke f, rate ḟ: a bit each for rebound (only if the
    damper is asymmetric), beyond the knee, bump stop, rebound stop and lift-off; and whether a cubic
    bump stop is engaged (the law is then not linear within its branch)."""
    code = (1 if q[0] != 1.0 and fd > 0.0 else 0) + (2 if abs(fd) > q[1] else 0)
    cubic = False
    if -f - q[3] > 0.0:
        code += 4
        cubic = q[5] != 0.0
    if f - q[6] > 0.0:
        code += 8
    if lifted:
        code += 16
    return code, cubic


@numba.njit(cache=True, inline="always")
def stop_force(f, q):
    """The stops' share of the suspension force at stroke f: < 0 bump (compression), > 0 rebound."""
    e_b = -f - q[3]
    e_r = f - q[6]
    return (-(q[4] * e_b + q[5] * e_b ** 3) if e_b > 0.0 else 0.0) + (q[7] * e_r if e_r > 0.0 else 0.0)
