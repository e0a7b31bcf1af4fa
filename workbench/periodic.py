"""The periodic engine: Newmark records by the discrete Fourier transform, without stepping.

On a commensurate road grid (:attr:`Road.period_samples` = N) every harmonic line m (f_m = mΔf)
is periodic over N samples, and so is the Newmark recurrence's periodic steady state (the
default ``initial='periodic'`` of :mod:`workbench.timedomain`). The recurrence is linear and
time invariant, so its steady response to line m is the line's complex amplitude times the
recurrence's transfer function at z_m = e^{iω_mΔt}: the Newmark-consistent transfer functions
of :mod:`workbench.transfer`, which hold at aliased lines too (the warp tan(ωΔt/2) has the
period of the sampling). Realization r of output y is therefore, sample by sample,

    y_n = Re Σ_m T_m z_m^n,    T_m = Σ_c Y_c(ω_m) a_{c,m},   a_{c,m} = A_{c,m} e^{iψ_{c,m}}

with Y_c the response to track c (right, left; delay and road velocity included) and a the
seeded amplitudes and phases of :func:`workbench.road.draw_phases`: the same road as the time
synthesis. This is the recurrence's own record, to rounding, without its 5 000 steps.

What each metric needs:

* mean squares, and F1: quadratic forms in the T_m. A record of qN + 1 samples (t = 0 to
  q periods inclusive) has Σ_n y_n² = q N Q + y_0², with y_0 = Re Σ_m T_m and, by Parseval,

      Q = Σ_b w_b P_b = ½ Re [ Σ_{r_i ≡ r_j} w T_i T̄_j + Σ_{r_i + r_j ≡ 0} w T_i T_j ]   (mod N)

  over ordered pairs of lines (i, j), r = m mod N their DFT bin, w = 1 for the mean square and
  w = W_k² of the line's one-third-octave band for F1 (the band method over whole periods).
  Expanding T into tracks splits Q into a deterministic part (|Y_c|² A_c²) and products
  a_{c,i} a_{c',j}^(*) that one matrix product applies to every realization at once.
* maxima (F3, peak load factors): the records themselves, by one inverse real FFT per signal
  of the lines folded onto their bins (aliased lines enter conjugated).

Costs per design (the transfer functions) are shared by all realizations; costs per
design-realization are a few matrix products and eight FFTs of N points.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.fft

from workbench.comfort import ComfortMetrics, band_weight
from workbench.ride import RideBands
from workbench.errors import InputError, NumericalError
from workbench.objectives import (
    CONTACT_THRESHOLDS, Metrics, contact_fraction, stroke_objective, wheel_peaks,
)
from workbench.profiles import draw_phases, unit_phasors
from workbench.road import Road
from workbench.transfer import DESIGN_BATCH, responses, road_lines
from workbench.model import check_linear, system_matrices
from workbench.vehicle import Vehicle


def periodic_supported(road: Road, initial: str) -> str | None:
    """None when the periodic engine computes this record exactly, else the reason it cannot.

    Needs the periodic initial state, a commensurate grid (period N samples), the analytic road
    velocity (finite differences at the record's ends are not periodic) and a record of whole
    periods plus the closing sample (qN + 1 samples, q >= 1).
    """
    if initial != "periodic":
        return "the record starts from rest (a transient is not periodic)"
    if not road.stationary:
        return "the road has events (a discrete obstacle is not periodic)"
    N = road.period_samples
    if N is None:
        return "the road grid is not commensurate (no period)"
    if road.velocity != "analytic":
        return "the road velocity is a finite difference of the sampled record"
    if road.n_samples < N + 1 or (road.n_samples - 1) % N:
        return f"the record ({road.n_samples} samples) is not a whole number of periods ({N} samples) plus one"
    return None


@dataclass(frozen=True, eq=False)
class PeriodicPlan:
    """Index tables of one road grid: lines, their DFT bins and the pair terms of the quadratic forms.

    Attributes
    ----------
    N : int; samples per period
    periods : int; q, the record holds qN + 1 samples
    bins : ndarray, shape (F,); DFT bin r_m folded into [0, N/2] of each line
    folded : ndarray, shape (F,), bool; the line enters its bin conjugated (r_m > N/2)
    fold_groups : tuple of (lines, bins, conjugate); bins unique within a group
    pairs_i, pairs_j : ndarray, shape (P,); lines of each random pair term
    pairs_ci, pairs_cj : ndarray, shape (P,); their tracks (0 right, 1 left)
    pairs_conj : ndarray, shape (P,), bool; the term is T_i T̄_j (else T_i T_j)
    pairs_mult : ndarray, shape (P,); multiplicity (symmetric partners counted once)
    band_weight2 : ndarray, shape (F,); W_k² of the band of each line's bin (0 outside 0.1-80 Hz)
    scale : ndarray, shape (F,); irfft weight of each line's bin (N at 0 and N/2, else N/2)
    """

    N: int
    periods: int
    bins: np.ndarray
    folded: np.ndarray
    fold_groups: tuple
    pairs_i: np.ndarray
    pairs_j: np.ndarray
    pairs_ci: np.ndarray
    pairs_cj: np.ndarray
    pairs_conj: np.ndarray
    pairs_mult: np.ndarray
    band_weight2: np.ndarray
    scale: np.ndarray


@functools.lru_cache(maxsize=16)
def periodic_plan(road: Road) -> PeriodicPlan:
    """Index tables of the road's line grid (cached per road; the arrays are read-only)."""
    N = road.period_samples
    reason = periodic_supported(road, "periodic")
    if reason is not None:
        raise InputError("road", road.to_dict(), f"a grid the periodic engine supports ({reason})")
    m = np.rint(road.frequencies / road.df).astype(np.int64)
    r = m % N
    folded = r > N // 2
    bins = np.where(folded, N - r, r)
    # Lines onto bins, in groups whose bins are unique (several lines can alias onto one bin).
    groups, remaining = [], np.arange(m.size)
    while remaining.size:
        _, first = np.unique(bins[remaining], return_index=True)
        take = remaining[np.sort(first)]
        for conj in (False, True):
            sel = take[folded[take] == conj]
            if sel.size:
                groups.append(_index_group(sel, bins[sel], conj))
        remaining = np.setdiff1d(remaining, take, assume_unique=True)
    # Random pair terms besides the cross-track term of every line (T_i T̄_i ∋ 2 Re Y_0 Ȳ_1 a_0 ā_1,
    # handled as a block). Same residue (r_i = r_j, i < j): T_i T̄_j; opposite residues
    # (r_i + r_j ≡ 0, i <= j): T_i T_j. Unordered pairs count twice for i ≠ j, as do the track
    # pairs (0, 1) and (1, 0) for i = j.
    order = np.argsort(r, kind="stable")
    rs = r[order]
    pi, pj, pci, pcj, pconj, pmult = [], [], [], [], [], []
    for conj, key in ((True, r), (False, (-r) % N)):
        lo = np.searchsorted(rs, key, side="left")
        hi = np.searchsorted(rs, key, side="right")
        for i in np.flatnonzero(hi > lo):
            for j in order[lo[i]:hi[i]]:
                if j < i or (conj and j == i):
                    continue
                for ci in (0, 1):
                    for cj in (0, 1):
                        if i == j and ci > cj:
                            continue  # (1, 0) is (0, 1): T_i T_i is symmetric
                        pi.append(i); pj.append(j); pci.append(ci); pcj.append(cj); pconj.append(conj)
                        pmult.append(1.0 if (i == j and ci == cj) else 2.0)
    band_f = bins / (N * road.dt)
    scale = np.where((bins == 0) | (2 * bins == N), float(N), N / 2.0)  # irfft weight of each line's bin
    arrays = [bins, folded, np.array(pi, dtype=np.int64), np.array(pj, dtype=np.int64),
              np.array(pci, dtype=np.int64), np.array(pcj, dtype=np.int64), np.array(pconj, dtype=bool),
              np.array(pmult), band_weight(band_f) ** 2, scale]
    for a in arrays:
        a.setflags(write=False)
    bins, folded, *pairs, weight2, scale = arrays
    return PeriodicPlan(N, (road.n_samples - 1) // N, bins, folded, tuple(groups), *pairs, weight2, scale)


def _index_group(lines: np.ndarray, bins: np.ndarray, conj: bool) -> tuple:
    """(line index, bin index, conjugate): slices where the indices run contiguously (the usual case)."""
    if lines.size > 1 and np.all(np.diff(lines) == 1) and abs(int(bins[1]) - int(bins[0])) == 1 \
            and np.all(np.diff(bins) == bins[1] - bins[0]):
        if bins[1] > bins[0]:
            return slice(int(lines[0]), int(lines[-1]) + 1), slice(int(bins[0]), int(bins[-1]) + 1), conj
        # decreasing bins: reverse the lines so that both run upwards
        rev = slice(int(lines[-1]), int(lines[0]) - 1 if lines[0] > 0 else None, -1)
        return rev, slice(int(bins[-1]), int(bins[0]) + 1), conj
    return lines, bins, conj


def realization_amplitudes(road: Road, seed: int, realizations: tuple[int, ...]) -> np.ndarray:
    """Complex line amplitudes a_{c,m} = A_{c,m} e^{iψ_{c,m}}, shape (R, 2, F): the seeded road."""
    amp = np.stack(road.amplitudes())  # (2, F)
    out = unit_phasors(draw_phases(road, seed, realizations))
    out *= amp
    return out


def periodic_metrics(x: np.ndarray, road: Road, vehicle: Vehicle, seed: int, realizations: tuple[int, ...],
                     *, chunk: int = 8) -> Metrics:
    """:func:`periodic_evaluation` without the ISO 2631-1 quantities."""
    return periodic_evaluation(x, road, vehicle, seed, realizations, chunk=chunk)[0]


def periodic_evaluation(x: np.ndarray, road: Road, vehicle: Vehicle, seed: int, realizations: tuple[int, ...],
                        *, chunk: int = 8, comfort: bool = False) -> tuple[Metrics, ComfortMetrics | None]:
    """Time-domain :class:`Metrics` of the periodic Newmark records, computed by the DFT.

    Equal to :func:`workbench.timedomain.record_metrics` of
    :func:`workbench.timedomain.simulate` (``initial='periodic'``) to rounding.

    Parameters
    ----------
    x : ndarray, shape (D, 6)
    road : Road
        Must satisfy :func:`periodic_supported`.
    realizations : tuple of int
    chunk : int
        Design-realization pairs whose records are held at once (the FFT stage; small chunks
        stay in cache).
    comfort : bool
        Also the ISO 2631-1 quantities (:class:`workbench.comfort.ComfortMetrics`) from the
        periodic records of the seat's vertical and the body's pitch and roll acceleration.
    """
    check_linear(vehicle, "the periodic engine (a linear time-invariant recurrence)")
    plan = periodic_plan(road)  # refuses a road the engine cannot reproduce
    road.warn_nyquist()
    lines = road_lines(road, vehicle, "newmark")
    a = realization_amplitudes(road, seed, realizations)  # (R, 2, F)
    R, F = a.shape[0], a.shape[-1]
    # Realization factors of the random terms of Q, stacked (real, imaginary) for one real product:
    # the cross-track term 2 a_0 ā_1 of every line, then the pair terms a_{c,i} a_{c',j}^(*).
    ai = a[:, plan.pairs_ci, plan.pairs_i]
    aj = a[:, plan.pairs_cj, plan.pairs_j]
    rho = np.concatenate([2.0 * a[:, 0] * a[:, 1].conj(),
                          ai * np.where(plan.pairs_conj, aj.conj(), aj) * plan.pairs_mult], axis=-1).T  # (F + P, R)
    rho = np.concatenate([rho.real, rho.imag])  # (2(F + P), R)
    A2 = (np.stack(road.amplitudes()) ** 2).reshape(2 * F)  # |a|² = A², the same for every realization
    # Re(Y a) = Σ Re Y Re a − Im Y Im a, on Y's interleaved (re, im) view: rows (Re a, −Im a) interleaved.
    a_flat = np.stack([a.real, -a.imag], axis=-1).reshape(R, 4 * F).T  # (4F, R)
    system = system_matrices(x, vehicle)  # one CasADi call for the batch
    parts = [_design_block(system[d:d + DESIGN_BATCH], plan, lines, a, rho, A2, a_flat, chunk, comfort, road.dt)
             for d in range(0, x.shape[0], DESIGN_BATCH)]
    metrics = Metrics.concatenate([m for m, _ in parts], axis=0)
    return metrics, ComfortMetrics.concatenate([c for _, c in parts], axis=0) if comfort else None


def _design_block(system, plan, lines, a, rho, A2, a_flat, chunk, comfort=False,
                  dt=None) -> tuple[Metrics, ComfortMetrics | None]:
    x = system.designs
    D, R, F, N, q = x.shape[0], a.shape[0], a.shape[-1], plan.N, plan.periods
    Y, rows = responses(system, lines, "record")  # (D, 33, 2F), track-major columns
    # Rows with mean squares: z, ż, z̈, f_d, the mean load factor (contiguous); with maxima: f_d, F_di/G_i.
    n_ms = rows["mean_load_factor"].stop
    seat = rows["zddot"].start  # z̈1
    stroke_rows, factor_rows = rows["stroke"], rows["wheel_load_factor"]
    peak_rows = [*range(stroke_rows.start, stroke_rows.stop), *range(factor_rows.start, factor_rows.stop)]
    if comfort:  # the records of the seat's z̈1, the body's pitch z̈3, roll z̈4 and heave z̈2 (ISO 2631-1, ride bands)
        peak_rows += [seat, seat + 2, seat + 3, seat + 1]
    n_rec = len(peak_rows)
    Yc = Y.reshape(D, -1, 2, F)
    Ym = Yc[:, :n_ms]
    # Quadratic forms Q (module docstring): one per mean-square row (w = 1) and F1 from the seat
    # row (w = W_k², last). Pr holds each row's coefficients of the random terms, the cross-track
    # term Y_0 Ȳ_1 of every line, then the pair terms, as [Re P, −Im P] so that Pr @ rho = Re(P ρ).
    nP, nQ = plan.pairs_i.size, n_ms + 1
    Pr = np.empty((D, nQ, 2 * (F + nP)))
    cross = Ym[:, :, 0] * Ym[:, :, 1].conj()  # (D, 29, F)
    Yflat = Y[:, :n_ms]  # (D, 29, 2F): column c·F + k
    Yi = Yflat[..., plan.pairs_ci * F + plan.pairs_i]  # (fancy indexing beats np.take here)
    Yj = Yflat[..., plan.pairs_cj * F + plan.pairs_j]
    np.conjugate(Yj, out=Yj, where=plan.pairs_conj)
    Yi *= Yj  # (D, 29, P): the pair terms
    Pr[:, :n_ms, :F] = cross.real
    Pr[:, :n_ms, F:F + nP] = Yi.real
    np.negative(cross.imag, out=Pr[:, :n_ms, F + nP:2 * F + nP])
    np.negative(Yi.imag, out=Pr[:, :n_ms, 2 * F + nP:])
    w_pair = plan.band_weight2[plan.pairs_i]
    Pr[:, -1] = Pr[:, seat] * np.concatenate([plan.band_weight2, w_pair, plan.band_weight2, w_pair])
    # The deterministic part Σ |Y_c|² A_c² w, on the interleaved (re, im) view of Y: one pass.
    Yf = Yflat.view(np.float64)  # (D, 29, 4F)
    Yf2 = np.square(Yf)
    det = np.empty((D, nQ))
    det[:, :n_ms] = Yf2 @ np.repeat(A2, 2)
    det[:, -1] = Yf2[:, seat] @ np.repeat(A2 * np.tile(plan.band_weight2, 2), 2)
    Q = 0.5 * (det[..., None] + Pr @ rho)  # (D, 30, R)
    y0 = Yf @ a_flat  # first (and closing) sample Re Σ T, (D, 29, R)
    ms = np.maximum((q * N * Q[:, :n_ms] + y0**2) / (q * N + 1), 0.0)  # clip rounding below 0 (zero rows)
    rms = np.sqrt(ms).transpose(0, 2, 1)  # (D, R, 29)
    F1 = np.sqrt(np.maximum(Q[:, -1], 0.0))
    # Records of the strokes and wheel load factors, for their maxima: lines into bins, one irfft.
    Yp = Yc[:, peak_rows] * plan.scale  # (D, 8, 2, F), weighted for irfft
    maxima = np.empty((D, R, 12))  # per wheel: the largest f_di, the largest |F_di/G_i|, the largest |f_di|
    iso = []
    ms_absolute = np.empty((D, R))  # F2 in the absolute convention, from the load-factor records
    contact = np.empty((D, R, len(CONTACT_THRESHOLDS), 4))  # the contact-force fractions, from the same records
    per = max(1, chunk // D)
    for r0 in range(0, R, per):
        ar = a[r0:r0 + per]  # (r, 2, F)
        C = np.zeros((D, n_rec, ar.shape[0], N // 2 + 1), dtype=complex)
        for sel, bins, conj in plan.fold_groups:
            T = Yp[:, :, None, 0, sel] * ar[None, None, :, 0, sel]
            T += Yp[:, :, None, 1, sel] * ar[None, None, :, 1, sel]
            C[..., bins] += T.conj() if conj else T
        rec = scipy.fft.irfft(C, n=N, axis=-1, overwrite_x=True)  # (D, 8, r, N): one period
        part = maxima[:, r0:r0 + per]
        part[..., :4], part[..., 8:] = wheel_peaks(rec[:, :4].transpose(0, 2, 1, 3))
        part[..., 4:8] = np.abs(rec[:, 4:8]).max(axis=-1).transpose(0, 2, 1)
        if comfort:  # q periods and the closing sample: the record record_metrics would see
            full = np.concatenate([np.tile(rec[:, 8:], q), rec[:, 8:, :, :1]], axis=-1).transpose(0, 2, 1, 3)
            iso.append(ComfortMetrics.from_records(full[:, :, 0], full[:, :, 1], full[:, :, 2], dt, periodic=True,
                                                   heave=full[:, :, 3], bands=RideBands.of(comfort)))
        m = np.abs(rec[:, 4:8]).mean(axis=1)  # (D, r, N): the four-wheel mean of |F_di/G_i| over one period
        # q periods and the closing sample (= the first), as the record of record_metrics
        ms_absolute[:, r0:r0 + per] = (q * np.square(m).sum(axis=-1) + np.square(m[..., 0])) / (q * N + 1)
        lf = rec[:, 4:8].transpose(0, 2, 1, 3)  # (D, r, 4, N): q periods and the closing sample, as above
        contact[:, r0:r0 + per] = (q * N * contact_fraction(lf) + contact_fraction(lf[..., :1])) / (q * N + 1)
    if not (np.all(np.isfinite(rms)) and np.all(np.isfinite(maxima))):  # NaN and Inf propagate to here
        bad = int(np.argmax(~(np.isfinite(rms).all(axis=(1, 2)) & np.isfinite(maxima).all(axis=(1, 2)))))
        raise NumericalError(f"the periodic Newmark response is NaN or Inf for design "
                             f"{np.array2string(x[bad], separator=', ')}")
    metrics = Metrics(rms_z=rms[..., rows["z"]], rms_zdot=rms[..., rows["zdot"]], rms_zddot=rms[..., rows["zddot"]],
                      F1=F1, F2=rms[..., rows["mean_load_factor"].start], F3=stroke_objective(maxima[..., :4]),
                      F3_absolute=stroke_objective(maxima[..., 8:]),
                      rms_stroke=rms[..., stroke_rows], peak_load_factor=maxima[..., 4:8],
                      F2_absolute=np.sqrt(ms_absolute), contact_fraction=contact)
    return metrics, ComfortMetrics.concatenate(iso, axis=1) if comfort else None

