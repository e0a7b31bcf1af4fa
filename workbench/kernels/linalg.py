"""Small dense linear algebra written out for the kernels: 4 × 4 LU with partial pivoting and its
solve, copies, products and Frobenius norms (numba's array expressions and BLAS bindings cost
seconds of compile time).
"""

from __future__ import annotations

import numpy as np

from workbench._numba import numba
from workbench.kernels.stack import KERNEL_MATH


@numba.njit(cache=True, inline="always")
def factor4(A, perm):
    """LU factors of a 4×4 matrix in place, with partial pivoting (row order in ``perm``); the
    diagonal of U holds its reciprocals (the solve multiplies)."""
    for j in range(4):
        perm[j] = j
    for col in range(4):
        piv = col
        for row in range(col + 1, 4):
            if abs(A[row, col]) > abs(A[piv, col]):
                piv = row
        if piv != col:
            for j in range(4):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            perm[col], perm[piv] = perm[piv], perm[col]
        inv = 1.0 / A[col, col]
        for row in range(col + 1, 4):
            A[row, col] *= inv
            for j in range(col + 1, 4):
                A[row, j] -= A[row, col] * A[col, j]
    for col in range(4):
        A[col, col] = 1.0 / A[col, col]


@numba.njit(cache=True, inline="always")
def lu_solve4(LU, perm, b, x, y):
    """x = A⁻¹ b from the factors of :func:`factor4` (y: work space of 4)."""
    for row in range(4):
        acc = b[perm[row]]
        for j in range(row):
            acc -= LU[row, j] * y[j]
        y[row] = acc
    for row in range(3, -1, -1):
        acc = y[row]
        for j in range(row + 1, 4):
            acc -= LU[row, j] * x[j]
        x[row] = acc * LU[row, row]


@numba.njit(cache=True, inline="always")
def copy2d(source, target):
    """target[...] = source for 2-D arrays, written out (array assignment costs seconds of compile time)."""
    for i in range(source.shape[0]):
        for j in range(source.shape[1]):
            target[i, j] = source[i, j]


@numba.njit(cache=True, fastmath=KERNEL_MATH)
def product_into(A, B, out):
    """out = A B for square matrices, written out (numba's BLAS binding takes seconds to compile)."""
    m = A.shape[0]
    for i in range(m):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(m):
            a = A[i, k]
            for j in range(m):
                out[i, j] += a * B[k, j]


@numba.njit(cache=True)
def frobenius(A):
    """‖A‖_F."""
    total = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            total += A[i, j] * A[i, j]
    return np.sqrt(total)


@numba.njit(cache=True, inline="always")
def factor8(A, perm):
    """LU factors of an 8×8 matrix in place, as :func:`factor4` (the controlled car's dense Newton step)."""
    for j in range(8):
        perm[j] = j
    for col in range(8):
        piv = col
        for row in range(col + 1, 8):
            if abs(A[row, col]) > abs(A[piv, col]):
                piv = row
        if piv != col:
            for j in range(8):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            perm[col], perm[piv] = perm[piv], perm[col]
        inv = 1.0 / A[col, col]
        for row in range(col + 1, 8):
            A[row, col] *= inv
            for j in range(col + 1, 8):
                A[row, j] -= A[row, col] * A[col, j]
    for col in range(8):
        A[col, col] = 1.0 / A[col, col]


@numba.njit(cache=True, inline="always")
def lu_solve8(LU, perm, b, x, y):
    """x = A⁻¹ b from the factors of :func:`factor8` (y: work space of 8)."""
    for row in range(8):
        acc = b[perm[row]]
        for j in range(row):
            acc -= LU[row, j] * y[j]
        y[row] = acc
    for row in range(7, -1, -1):
        acc = y[row]
        for j in range(row + 1, 8):
            acc -= LU[row, j] * x[j]
        x[row] = acc * LU[row, row]
