"""Bit-reproducible linear algebra: the same numbers serial, threaded or on a cluster.

OpenBLAS splits a matrix product over its threads, and with a different thread count some
products round differently in the last bit. Dask workers run one BLAS thread each, so every
kernel whose numbers must match a serial run computes under :func:`serial_blas`.
"""

from __future__ import annotations

import functools

from threadpoolctl import ThreadpoolController


@functools.cache
def _controller() -> ThreadpoolController:
    return ThreadpoolController()  # inspecting the loaded libraries once costs about 0.5 ms


def serial_blas():
    """Context manager: BLAS on one thread inside (about 20 µs to enter and leave)."""
    return _controller().limit(limits=1, user_api="blas")
