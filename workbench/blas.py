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
    """The controller of every BLAS loaded. It sees only the libraries loaded when it is made, and scipy
    brings its own OpenBLAS beside numpy's: made before ``scipy.linalg`` was first imported, it left
    scipy's BLAS on all threads, and a serial study's last bits depended on what ran first."""
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS)
    return ThreadpoolController()  # inspecting the loaded libraries once costs about 0.5 ms


def serial_blas():
    """Context manager: BLAS on one thread inside (about 20 µs to enter and leave)."""
    return _controller().limit(limits=1, user_api="blas")
