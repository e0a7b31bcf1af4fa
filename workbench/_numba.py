"""numba, imported with Ctrl-C held back until the import is over.

numba's C extension imports its siblings itself; a KeyboardInterrupt that arrives in the middle
is printed as a traceback and re-raised as ``ImportError: numba._devicearray failed to import``,
which the command line could only report as an internal error. The import takes 0.3-1 s, so a
Ctrl-C in that window is deferred and raised as the KeyboardInterrupt it was once numba is in.
Imported only by the modules that compile kernels, so a process that never runs one never
imports numba.
"""

from __future__ import annotations

import signal
import sys
import threading


def _import_deferring_interrupts():
    previous = signal.getsignal(signal.SIGINT)
    if (threading.current_thread() is not threading.main_thread() or "numba.core.cgutils" in sys.modules
            or not callable(previous)):  # handlers are set only in the main thread; SIG_IGN stays as it is
        import numba.core.cgutils  # noqa: F401
        return
    caught = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        import numba.core.cgutils  # noqa: F401 - numba itself and the module the kernels' intrinsics use
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        previous(signal.SIGINT, caught[0])  # Python's default handler raises KeyboardInterrupt here


_import_deferring_interrupts()

import numba  # noqa: E402 - already imported above; bound here for the importers
from numba.core import cgutils, types  # noqa: E402

__all__ = ["numba", "cgutils", "types"]
