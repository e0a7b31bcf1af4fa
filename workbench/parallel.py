"""Scale-out on Dask: population evaluations and sweeps on a ``dask.distributed`` cluster.

``executor("local")`` starts a :class:`distributed.LocalCluster` of single-threaded worker
processes on loopback (``"local-tls"``: with temporary TLS credentials);
``executor("tls://host:8786")`` connects to an existing scheduler over TLS (certificates from the
Dask configuration, or given); ``executor("tcp://host:8786")`` over plain TCP, with a warning
unless on loopback;
``executor(None)`` is serial. Work is split over designs in chunks whose size is a multiple of
the transfer functions' design batch (:data:`workbench.transfer.DESIGN_BATCH`), so that every design is computed in the same
batch composition as in a serial run: a time-domain result does not depend on its batch at all,
and the frequency domain's does not within aligned chunks. The same seed therefore gives the
same numbers, bit for bit, serial or parallel, on one kind of machine (a cluster of different
CPUs or BLAS builds may differ in the last bits).

Workers only compute; the study archive is written by the driving process alone, one
transaction per generation, so a worker that dies loses nothing stored. Dask resubmits the
tasks of a dead worker to the others (``retries`` covers tasks that raise).
"""

from __future__ import annotations

import warnings
from functools import partial
from typing import Any, Callable, Sequence

import numpy as np

from workbench.errors import InputError
from workbench.frequency import frequency_evaluate
from workbench.transfer import DESIGN_BATCH


class SerialExecutor:
    """Runs every chunk in this process."""

    n_workers = 1
    address = "serial"

    def map(self, fn: Callable, chunks: Sequence[Any]) -> list:
        return [fn(c) for c in chunks]

    def close(self) -> None:
        pass


class DaskExecutor:
    """Runs chunks on a dask.distributed cluster.

    ``address``: ``"local"`` (a LocalCluster on loopback), ``"local-tls"`` (the same with temporary
    TLS credentials: encrypted and authenticated), ``"tls://host:port"`` (a scheduler reached over
    TLS, with the certificates of the Dask configuration or of ``tls``) or ``"tcp://host:port"``
    (plain TCP: warned about unless on loopback). ``tls``: optional paths ``(ca, cert, key)``.
    """

    def __init__(self, address: str, *, n_workers: int | None = None, retries: int = 2,
                 tls: tuple[str, str, str] | None = None) -> None:
        try:
            from distributed import Client, LocalCluster
            from distributed.security import Security
        except ImportError:
            raise InputError("--dask", address, "an installed dask.distributed (pip install '.[dask]')") from None
        self.retries = retries
        self._cluster = None
        if address in ("local", "local-tls"):
            import os
            secure = {}
            if address == "local-tls":
                try:
                    secure = {"security": Security.temporary(), "protocol": "tls://"}
                except ImportError:
                    raise InputError("--dask", address, "the cryptography package for temporary TLS credentials "
                                     "(pip install '.[dask]')") from None
            self._cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                                         processes=True, host="127.0.0.1", dashboard_address=None, **secure)
            self.client = Client(self._cluster)
        else:
            scheme = _check_address(address)
            if scheme == "tls" and tls is None:
                raise InputError("--dask", address, "a tls:// scheduler with its credentials, --dask-tls CA,CERT,KEY "
                                 "(or 'local-tls' for a cluster on this machine)")
            security = None
            if tls is not None:
                ca, cert, key = tls
                security = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key,
                                    require_encryption=True)
            elif scheme == "tcp" and not _loopback(address):
                warnings.warn(f"the traffic to {address} is neither encrypted nor authenticated: anyone on the "
                              "network can read it or send the workers code; use a tls:// scheduler", SecurityWarning,
                              stacklevel=2)
            try:
                self.client = Client(address, timeout=20, security=security)
            except (OSError, TimeoutError) as exc:
                raise InputError("--dask", address, f"the address of a reachable Dask scheduler ({exc})") from None
            except (MemoryError, ValueError, TypeError, EOFError) as exc:  # something answered, not in Dask's tongue
                raise InputError("--dask", address, "the address of a Dask scheduler (what answers there does not "
                                 f"speak Dask's protocol: {type(exc).__name__})") from None
        self.address = self.client.scheduler.address

    @property
    def n_workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def map(self, fn: Callable, chunks: Sequence[Any]) -> list:
        futures = self.client.map(fn, list(chunks), retries=self.retries, pure=False)
        return self.client.gather(futures)

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


class SecurityWarning(UserWarning):
    """Traffic to a cluster that is neither encrypted nor authenticated."""


def _check_address(address: str) -> str:
    """The scheme of a scheduler's address SCHEME://HOST:PORT ('tcp' when none is written), its port an
    integer from 1 to 65535; else an InputError naming --dask."""
    accepted = "'local', 'local-tls', tls://HOST:PORT or tcp://HOST:PORT (PORT from 1 to 65535)"
    scheme, _, rest = address.rpartition("://")
    scheme = scheme or "tcp"
    host, _, port = rest.rpartition(":")
    if scheme not in ("tcp", "tls") or not host.strip("[]") or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise InputError("--dask", address, accepted)
    return scheme


def _loopback(address: str) -> bool:
    import ipaddress
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def executor(address: str | None, *, tls: tuple[str, str, str] | None = None):
    """Serial for None, else a :class:`DaskExecutor` (``"local"``, ``"local-tls"`` or a scheduler address)."""
    return SerialExecutor() if address in (None, "", "serial") else DaskExecutor(address, tls=tls)


def design_chunks(n: int, n_workers: int) -> list[slice]:
    """Split n designs into about one chunk per worker, each a multiple of :data:`DESIGN_BATCH`."""
    size = max(DESIGN_BATCH, int(np.ceil(n / max(1, n_workers) / DESIGN_BATCH)) * DESIGN_BATCH)
    return [slice(i, min(n, i + size)) for i in range(0, n, size)]


def map_designs(fn: Callable[[np.ndarray], Any], X: np.ndarray, pool) -> list:
    """Apply ``fn`` to chunks of the rows of X on ``pool``; results in chunk order."""
    X = np.atleast_2d(X)
    return pool.map(fn, [X[s] for s in design_chunks(len(X), pool.n_workers)])


def frequency_sweep(X: np.ndarray, pool, **kwargs) -> np.ndarray:
    """Frequency-domain objectives (n, 3) of many designs, chunked over the pool's workers."""
    parts = map_designs(partial(_frequency_objectives, kwargs=kwargs), X, pool)
    return np.concatenate(parts, axis=0)


def _frequency_objectives(X: np.ndarray, kwargs: dict) -> np.ndarray:
    return frequency_evaluate(X, outputs="objectives", **kwargs).objectives()
