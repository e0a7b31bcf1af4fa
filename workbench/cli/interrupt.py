"""Ctrl-C and the stop signals: a command stops where it is, says so, and exits 130 (SIGTERM 143,
SIGHUP 129) with its outputs complete, even when the interrupt lands inside a library's finalizer.
"""

from __future__ import annotations

import os
import signal
import sys
import threading


def _quiet_after_interrupt(unraisable) -> None:
    """The console script's hook for errors in finalizers: none is printed once a Ctrl-C has reached
    the command. An interrupt can leave a library's object half closed (freed but not marked so),
    and its finalizer then raises below the resume message. ``WORKBENCH_DEBUG=1`` prints them all."""
    if (_SIGINTS or issubclass(unraisable.exc_type, KeyboardInterrupt)) and not os.environ.get("WORKBENCH_DEBUG"):
        return
    sys.__unraisablehook__(unraisable)


def _exit_without_finalizers(code: int) -> None:
    """Leave after a Ctrl-C without finalizing the libraries' objects.

    A KeyboardInterrupt lands between any two bytecodes, so it can leave a library's object half
    closed (freed but not marked so), which finalizing it at exit would free again. The command's
    outputs are complete by now (archive committed and unlocked, files written), so the process
    flushes its streams, runs the ``atexit`` callbacks (the CasADi JIT's temporary folder is removed
    there) and exits.
    """
    import atexit
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more reaches it anyway
            pass
    atexit._run_exitfuncs()
    os._exit(code)


_SIGINTS: list[int] = []  # one entry per Ctrl-C that reached the running command


_REDELIVER_AFTER_S = 0.02  # long enough for the finalizer that dropped the Ctrl-C to have returned


def _on_sigint(signum, frame):
    _SIGINTS.append(signum)
    raise KeyboardInterrupt


#: The signals that stop a command as a Ctrl-C does (the same resume message), with their exit status
#: 128 + signal number: SIGINT 130, SIGTERM 143, SIGHUP 129.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


def _exit_status(code: int) -> int:
    """130 for an interrupted command becomes 128 + the number of the signal that stopped it."""
    stops = [s for s in _SIGINTS if s in STOP_SIGNALS]
    return 128 + int(stops[0]) if code == 130 and stops else code


def _on_unraisable(unraisable) -> None:
    """Deliver again a Ctrl-C that Python dropped because it arrived inside a finalizer.

    A KeyboardInterrupt raised in a ``__del__``, a weakref callback or a garbage-collector
    callback cannot propagate: Python prints it as "Exception ignored in ..." and the command
    runs on (a library's ``__del__`` during a numba compile is such a window). Here it
    is sent again from a helper thread a moment later, when the main thread runs ordinary code
    once more; should it land in a finalizer again, this repeats. Other unraisable errors go to
    the hook that was there before.
    """
    if issubclass(unraisable.exc_type, KeyboardInterrupt):
        timer = threading.Timer(_REDELIVER_AFTER_S, _redeliver)
        timer.daemon = True
        timer.start()
        return
    _PREVIOUS_UNRAISABLEHOOK[-1](unraisable)


def _redeliver() -> None:
    if _PREVIOUS_UNRAISABLEHOOK:  # the command still runs (its handler may be numba's import guard)
        import _thread
        _thread.interrupt_main(_SIGINTS[-1] if _SIGINTS else signal.SIGINT)  # the signal that was dropped


_PREVIOUS_UNRAISABLEHOOK: list = []  # the hook main replaced, while a command runs


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is the command's answer to a Ctrl-C.

    Not only a KeyboardInterrupt: one raised inside a library call may come out as that
    library's own error (CasADi's typemaps turn it into a TypeError and drop it; numba's import
    into an ImportError), so any error after a Ctrl-C reached the command counts as the interruption.
    """
    if _SIGINTS:
        return True
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
