"""The compiled kernel of the road's FFT synthesis (:func:`workbench.profiles.harmonic_sums_fft`).

Imported on first synthesis, so that a process that never synthesizes a road does not import numba.
"""

from __future__ import annotations

import math

from workbench._numba import in_chunks, numba, read_only


def fold_harmonics(phase, scale, sign, omega, target, derivative, even, half):
    """Add each harmonic's coefficient to its bin of the half spectrum ``half`` (zeroed; shape
    (1 + derivative, B, N//2 + 1)), for B records of period N, the records in chunks on the
    kernels' threads (``even``: N is even).

    phase, scale (B, K): ψ_k and A_k times the bin's weight; sign (K): −1 where the harmonic is
    folded (conjugated); omega (K): 2π f_k times that sign; target (K): the bin. Record b gets
    c_k = scale (cos ψ_k + i sign sin ψ_k) and, with ``derivative``, i omega_k c_k, rounded as numpy's
    complex products would round them (the records are bit-identical to a numpy fold). Harmonics
    are added in their order, as the runs of :func:`workbench.road._fold_plan` add them. Bins 0 and,
    for an even N, N/2 keep their real parts only (each is its own conjugate).
    """
    phase, scale, sign, omega, target = read_only(phase, scale, sign, omega, target)
    in_chunks(_fold, phase.shape[0], phase, scale, sign, omega, target, bool(derivative), bool(even), half)


@numba.njit(cache=True, nogil=True)
def _fold(lo, hi, phase, scale, sign, omega, target, derivative, even, half):
    """The records lo to hi - 1 of :func:`fold_harmonics`."""
    K = phase.shape[1]
    last = half.shape[-1] - 1
    for b in range(lo, hi):
        for h in range(K):
            re = math.cos(phase[b, h]) * scale[b, h]
            im = (math.sin(phase[b, h]) * scale[b, h]) * sign[h]
            k = target[h]
            half[0, b, k] += complex(re, im)
            if derivative:
                half[1, b, k] += complex(-(im * omega[h]), re * omega[h])
        for p in range(half.shape[0]):
            half[p, b, 0] = half[p, b, 0].real
            if even:
                half[p, b, last] = half[p, b, last].real
