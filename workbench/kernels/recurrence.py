"""The linear car's compiled Newmark recurrence (one solve per step with the factored effective
stiffness, statistics streamed as the Newton kernel's), and the search for the pre-roll after which a
start from rest has forgotten its initial state (:func:`decay_steps`).
"""

from __future__ import annotations

import numpy as np

from workbench._numba import in_chunks, numba, read_only
from workbench.kernels.laws import stroke_rows
from workbench.kernels.linalg import copy2d, frobenius, product_into
from workbench.kernels.stack import KERNEL_MATH, stack_array
from workbench.kernels.statistics import N_STATS, accumulate, keep_accelerations, start_statistics


@numba.njit(cache=True, nogil=True, fastmath=KERNEL_MATH)
def _linear_pairs(lo, hi, KhatT, CT, K, M, S, G, kt, ct, r, rd, first, n, period, s0, dt, statistics, accelerations,
                  acc_out, stats, final):
    """The pairs lo to hi - 1 of :func:`linear_newmark`, serially, without the GIL."""
    R = r.shape[0]
    b0, b1, b2 = 4.0 / (dt * dt), 2.0 / dt, 4.0 / dt
    no_stops = np.empty((4, 8))  # the linear car's element laws, at each corner
    for i in range(4):
        no_stops[i, 0], no_stops[i, 1], no_stops[i, 2], no_stops[i, 3] = 1.0, np.inf, 1.0, np.inf
        no_stops[i, 4], no_stops[i, 5], no_stops[i, 6], no_stops[i, 7] = 0.0, 0.0, np.inf, 0.0
    for pair in range(lo, hi):
        d = pair // R
        rr = pair % R
        Kh, Cd = numba.carray(stack_array(64, np.float64), (8, 8)), numba.carray(stack_array(64, np.float64), (8, 8))
        for i in range(8):  # explicit loops: a slice assignment costs seconds of compile time
            for j in range(8):
                Kh[i, j], Cd[i, j] = KhatT[d, i, j], CT[d, i, j]
        Sh, sw = numba.carray(stack_array(16, np.float64), (4, 4)), numba.carray(stack_array(4, np.float64), 4)
        stroke_rows(S, d, Sh, sw)
        per_dof = numba.carray(stack_array(48, np.float64), (6, 8))  # z, ż, z̈, right-hand side, work, masses
        z, v, a, rhs, w, Md = per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4], per_dof[5]
        for i in range(8):
            z[i], v[i], Md[i] = s0[d, rr, i], s0[d, rr, 8 + i], M[d, i]
        per_corner = numba.carray(stack_array(8, np.float64), (2, 4))  # tyre forces, static loads
        Ts, Gd = per_corner[0], per_corner[1]
        for i in range(4):
            Gd[i] = G[d, i]
        st = numba.carray(stack_array(N_STATS, np.float64), N_STATS)
        start_statistics(st)
        ru, rdu = r[rr], rd[rr]
        j0 = first[d] % period
        for i in range(8):  # z̈_0 by equilibrium
            acc = kt * ru[i - 4, j0] + ct * rdu[i - 4, j0] if i >= 4 else 0.0
            for j in range(8):
                acc -= Cd[j, i] * v[j] + K[d, i, j] * z[j]
            a[i] = acc / Md[i]
        k = j0 - 1
        for step in range(n[d]):
            k = k + 1 if k + 1 < period else 0  # the road's sample
            if step > 0:
                for i in range(8):
                    w[i] = b1 * z[i] + v[i]
                    rhs[i] = Md[i] * (b0 * z[i] + b2 * v[i] + a[i])
                for i in range(4):
                    rhs[4 + i] += kt * ru[i, k] + ct * rdu[i, k]
                for j in range(8):
                    wj = w[j]
                    for i in range(8):
                        rhs[i] += Cd[j, i] * wj
                for i in range(8):
                    w[i] = 0.0
                for j in range(8):
                    rj = rhs[j]
                    for i in range(8):
                        w[i] += Kh[j, i] * rj
                for i in range(8):
                    dz = w[i] - z[i]
                    a[i] = b0 * dz - b2 * v[i] - a[i]
                    v[i] = b1 * dz - v[i]
                    z[i] = w[i]
            if not statistics:
                continue
            for i in range(4):
                Ts[i] = kt * (ru[i, k] - z[4 + i]) + ct * (rdu[i, k] - v[4 + i])
            accumulate(st, z, v, a, Ts, Sh, sw, Gd, no_stops, 0.0, False, 0)
            if accelerations:
                keep_accelerations(acc_out, d, rr, step, a)
        for j in range(8):
            final[d, rr, j] = z[j]
            final[d, rr, 8 + j] = v[j]
        for j in range(N_STATS):
            stats[d, rr, j] = st[j]


def linear_newmark(KhatT, CT, K, M, S, G, kt, ct, r, rd, first, n, period, s0, dt, statistics, accelerations,
                   acc_out, stats, final):
    """The linear car's Newmark step (β = 1/4, γ = 1/2) in its effective-stiffness form, for D designs ×
    R realizations in parallel over the pairs:

        K̂ z_{n+1} = P_{n+1} + M (b₀ z_n + (4/dt) ż_n + z̈_n) + C (b₁ z_n + ż_n),   K̂ = K + b₁ C + b₀ M,
        ż_{n+1} = b₁ (z_{n+1} − z_n) − ż_n,   z̈_{n+1} = b₀ (z_{n+1} − z_n) − (4/dt) ż_n − z̈_n,

    with b₀ = 4/dt², b₁ = 2/dt: the recurrence of :func:`workbench.timedomain.newmark_recurrence`
    rearranged (two 8 × 8 products a step instead of its 16 × 16 and input matrices).

    KhatT (D, 8, 8) K̂⁻¹ transposed and CT (D, 8, 8) C transposed (the products then run down
    contiguous columns); K (D, 8, 8) for z̈_0 by equilibrium; M (D, 8) diagonal masses; S (D, 4, 8)
    stroke rows; G (D, 4) static wheel loads; k_t, c_t the tyre, whose force P = k_t r + c_t ṙ on the
    wheels is the road's input; r, rd (R, 4, ·) the road at the four wheels, of which design d steps
    the n[d] samples from first[d] on, modulo ``period`` (a pre-roll wraps around the road's period);
    s0 (D, R, 16). Outputs as :func:`newmark_newton`'s ``stats``, ``final``, ``acc_out``; without
    ``statistics`` only ``final`` (a pre-roll).
    """
    KhatT, CT, K, M, S, G, r, rd, first, n, s0 = read_only(KhatT, CT, K, M, S, G, r, rd, first, n, s0)
    in_chunks(_linear_pairs, KhatT.shape[0] * r.shape[0], KhatT, CT, K, M, S, G, float(kt), float(ct), r, rd, first,
              n, int(period), s0, float(dt), bool(statistics), bool(accelerations), acc_out, stats, final)


@numba.njit(cache=True)
def decay_steps(Phi, tolerance, longest):
    """Per stacked matrix Φ (D, m, m): the smallest n with ‖Φⁿ‖_F ≤ ``tolerance`` where the norm
    decreases with n, and in any case an n at which it holds (checked, not assumed); −1 if none is
    found within ``longest`` steps. Squaring gives Φ^(2^k) up to the first K that is small enough;
    bisection over the lower bits then finds the last n < 2^K that is not, and n + 1 is checked.
    Serial, about 20 µs a design; no array assignment, which would cost seconds of compile time."""
    D, m = Phi.shape[0], Phi.shape[1]
    out = np.full(D, -1, dtype=np.int64)
    squarings = 1
    while (1 << (squarings - 1)) < longest:
        squarings += 1
    powers = np.empty((squarings, m, m))  # Φ^(2^k)
    Q, trial = np.empty((m, m)), np.empty((m, m))
    for d in range(D):
        copy2d(Phi[d], powers[0])
        K = -1
        for k in range(squarings):
            if k > 0:
                product_into(powers[k - 1], powers[k - 1], powers[k])
            if frobenius(powers[k]) <= tolerance:
                K = k
                break
        if K <= 0:
            out[d] = 1 if K == 0 else -1
            continue
        copy2d(powers[K - 1], Q)  # the norm at 2^(K-1) is above the tolerance
        n = 1 << (K - 1)
        for j in range(K - 2, -1, -1):
            product_into(Q, powers[j], trial)
            if frobenius(trial) > tolerance:
                copy2d(trial, Q)
                n += 1 << j
        product_into(Q, Phi[d], trial)
        out[d] = n + 1 if frobenius(trial) <= tolerance else 1 << K
    return out
