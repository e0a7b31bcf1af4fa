"""numba for the compiled kernels: imported with Ctrl-C held back, and run on threads.

**The import.** numba's C extension imports its siblings itself; a KeyboardInterrupt that
arrives in the middle is printed as a traceback and re-raised as ``ImportError:
numba._devicearray failed to import``, which the command line could only report as an internal
error. A Ctrl-C during the import is therefore deferred and raised as a KeyboardInterrupt once
numba is in. Imported only by the modules that compile kernels, so
a process that never runs one never imports numba.

**The threads.** The kernels are plain loops that release the GIL; :func:`in_chunks` runs one
over its items in equal contiguous chunks on :data:`THREADS` threads. Not numba's
``parallel=True``: its passes analyse and optimize a kernel's whole body a second time (several
times the compile time, for steps no faster; benchmarks/README.md), and its OpenMP threads spin
after each parallel loop, taking the cores from the next kernel's threads.
"""

from __future__ import annotations

import concurrent.futures
import functools
import importlib
import os
import signal
import sys
import threading
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows has no fcntl: there each process compiles what it needs
    fcntl = None

import numpy as np


def _import_deferring_interrupts():
    previous = signal.getsignal(signal.SIGINT)
    if (threading.current_thread() is not threading.main_thread() or "numba.core.cgutils" in sys.modules
            or not callable(previous)):  # handlers are set only in the main thread; SIG_IGN stays as it is
        importlib.import_module("numba.core.cgutils")
        return
    caught = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        importlib.import_module("numba.core.cgutils")  # numba, and the module the kernels' intrinsics use
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        previous(signal.SIGINT, caught[0])  # Python's default handler raises KeyboardInterrupt here


_import_deferring_interrupts()

import numba  # noqa: E402 - already imported above; bound here for the importers
from numba.core import caching, cgutils, types  # noqa: E402

__all__ = ["numba", "cgutils", "types", "THREADS", "call_kernel", "in_chunks", "read_only", "KERNEL_SOURCES"]

#: The sources the compiled kernels are built from, relative to the package: the kernels, the element laws
#: they compile (workbench.elements, workbench.control) and the modules whose constants they freeze at compile time.
KERNEL_SOURCES = ("_numba.py", "_synthesis.py", "elements.py", "control.py", "objectives.py", "newmark.py", "kernels")


def kernel_cache_dir() -> str | None:
    """The folder of the compiled kernels' cache, named by a hash of :data:`KERNEL_SOURCES`.

    numba's cache checks only the file of each cached function, not the files of the functions it inlines
    nor the constants it froze; a kernel edited in one file would otherwise run stale code compiled from
    another. Under the user's ``NUMBA_CACHE_DIR`` when set, else under ``$XDG_CACHE_HOME`` (``~/.cache``);
    None (numba's own places) when that cannot be written."""
    import hashlib
    package, digest = PACKAGE, hashlib.sha256()
    for name in KERNEL_SOURCES:
        path = package / name
        for source in (sorted(path.glob("*.py")) if path.is_dir() else [path]):
            digest.update(f"{source.relative_to(package)}\n".encode() + source.read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "suspension-workbench")
    folder = os.path.join(base, "numba-" + digest.hexdigest()[:16])
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


class PackageCacheLocator(caching._CacheLocator):
    """Where numba caches a kernel of this package: in :data:`KERNEL_CACHE`, under the kernel's file's
    path relative to the package, and stamped by the file's content.

    numba's own locators name the cache by the source file's absolute path, so each copy of the package
    (a checkout, its installed copy in site-packages) compiled every kernel again. Keyed by the package's
    relative path and the sources' hash instead, one compile serves every copy on the machine: pytest on a
    checkout, the installed ``workbench`` command, notebooks, subprocesses and Dask workers alike."""

    def __init__(self, py_func, py_file: str, relative: Path):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(KERNEL_CACHE, *relative.parent.parts, relative.stem)

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        import hashlib
        return hashlib.sha256(Path(self._py_file).read_bytes()).hexdigest()

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if KERNEL_CACHE is None:
            return None
        try:
            relative = Path(py_file).resolve().relative_to(PACKAGE)
        except (OSError, ValueError):  # not a file of this package: numba's own locators
            return None
        self = cls(py_func, py_file, relative)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


PACKAGE = Path(__file__).resolve().parent
#: The kernels' cache folder (:func:`kernel_cache_dir`), None where it cannot be written.
KERNEL_CACHE = kernel_cache_dir()
# First among numba's locators (it declines every file outside this package). The class list is numba's
# own attribute (of CacheImpl, _CacheImpl before numba 0.61), read each time a cached function is defined.
_LOCATORS = getattr(caching, "CacheImpl", None) or caching._CacheImpl
_LOCATORS._locator_classes[:] = [PackageCacheLocator] + [
    cls for cls in _LOCATORS._locator_classes if cls.__name__ != PackageCacheLocator.__name__]

#: Threads a kernel runs on: numba's setting (NUMBA_NUM_THREADS, by default the CPU count).
THREADS = numba.config.NUMBA_NUM_THREADS


@functools.cache
def _pool() -> concurrent.futures.ThreadPoolExecutor:
    return concurrent.futures.ThreadPoolExecutor(max(THREADS - 1, 1), thread_name_prefix="workbench-kernel")


os.register_at_fork(after_in_child=_pool.cache_clear)  # a forked child has none of its parent's threads


#: What the first use of a kernel on a machine costs (seconds of compilation, measured on two cores;
#: docs/method.md), for the notice printed when a first call takes longer than COMPILE_NOTICE_AFTER_S.
COMPILE_SECONDS = {"_newton_pairs": ("the nonlinear car's Newton kernel", 15), "_linear_pairs": ("the linear "
                   "recurrence kernel", 2)}
COMPILE_NOTICE_AFTER_S = 1.5


def _compile_notice(kernel) -> "threading.Timer | None":
    """A timer that says, on stderr, that a kernel's first call is compiling it, if it takes a while
    (a cached kernel loads in well under a second, and nothing is printed)."""
    if getattr(kernel, "signatures", True):  # compiled or loaded already in this process
        return None
    what, seconds = COMPILE_SECONDS.get(kernel.__name__, (f"the kernel {kernel.__name__}", 1))
    text = (f"workbench: loading {what} from the kernel cache (slower than usual: the machine is busy) ..."
            if _in_cache(kernel) else
            f"workbench: compiling {what} (its first use on this machine; about {seconds} s on two cores, "
            "then cached; 'workbench warmup' compiles every kernel at once) ...")
    timer = threading.Timer(COMPILE_NOTICE_AFTER_S, lambda: print(text, file=sys.stderr, flush=True))
    timer.daemon = True
    timer.start()
    return timer


def _in_cache(kernel) -> bool:
    """Whether numba's cache holds this kernel (its index file exists; numba's layout, read defensively: False
    when it cannot tell). The cache folder is keyed by the kernels' sources, so an entry there is current."""
    try:
        return os.path.exists(kernel._cache._cache_file._index_path)
    except (AttributeError, TypeError):
        return False


def read_only(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Read-only C-contiguous views of a kernel's input arrays. numba compiles a kernel once per
    combination of argument types, and a read-only array is another type: a cached road (read-only)
    and a fresh one (writable) would otherwise compile the same kernel twice. Passing every input
    this way gives each kernel one signature."""
    views = []
    for array in arrays:
        view = np.ascontiguousarray(array).view()
        view.flags.writeable = False
        views.append(view)
    return tuple(views)


def _compile_once(kernel, args: tuple) -> None:
    """A kernel's first use in this process, its compile for the types of ``args`` (or its load from the
    cache), under an exclusive lock on a file in :data:`KERNEL_CACHE`: processes that start together on a
    cold cache (pytest-xdist's workers, Dask workers, a notebook beside a command) then compile each
    kernel once, and the others wait and load it. The lock goes with the process that holds it, whatever
    ends it; the call itself runs outside it."""
    if (getattr(kernel, "signatures", True) or not hasattr(kernel, "compile")  # compiled, or not a numba kernel
            or KERNEL_CACHE is None or fcntl is None):
        return
    with open(os.path.join(KERNEL_CACHE, "compile.lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            kernel.compile(tuple(numba.typeof(arg) for arg in args))
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def call_kernel(kernel, *args):
    """``kernel(*args)`` in this thread, its first use under :func:`_compile_once`'s lock (for the kernels
    that are not run in chunks)."""
    _compile_once(kernel, args)
    return kernel(*args)


def in_chunks(kernel, items: int, *args) -> None:
    """``kernel(lo, hi, *args)`` over the items 0 to ``items`` - 1 in equal contiguous chunks, one
    per thread of :data:`THREADS`, this thread among them. The kernels compute each item on its
    own, so their numbers do not depend on the chunking, nor on the thread count."""
    notice = _compile_notice(kernel)
    try:
        _compile_once(kernel, (0, items, *args))
        _in_chunks(kernel, items, *args)
    finally:
        if notice is not None:
            notice.cancel()


def _in_chunks(kernel, items: int, *args) -> None:
    chunks = min(items, THREADS)
    if chunks <= 1:
        kernel(0, items, *args)
        return
    bounds = [items * i // chunks for i in range(chunks + 1)]
    futures = [_pool().submit(kernel, bounds[i], bounds[i + 1], *args) for i in range(1, chunks)]
    try:
        kernel(0, bounds[1], *args)  # the first chunk on this thread
    except BaseException:
        # Raised at once, without waiting for the other chunks (their results are dropped with
        # this call's outputs): a Ctrl-C during a first call's compile can leave llvmlite's lock
        # taken (it lands between the lock's acquire and its `with` block), and a worker
        # compiling the same kernel then waits for that lock for ever.
        for future in futures:
            future.cancel()
        raise
    for future in futures:
        future.result()
