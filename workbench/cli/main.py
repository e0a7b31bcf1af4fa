"""The ``workbench`` parser, the dispatch to a command and the exit statuses (0, 1 internal error,
2 bad input, 3 numerical failure, 4 full disk, 130 interrupted).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings
from typing import Sequence

from workbench.cli.analyses import add_parsers as add_analysis_parsers
from workbench.cli.bound import add_parser as add_bound_parser, cmd_bound
from workbench.cli.analyses import (
    cmd_compare, cmd_compare_designs, cmd_evaluate, cmd_modal, cmd_road, cmd_sweep, cmd_warmup,
)
from workbench.cli.interrupt import (
    STOP_SIGNALS, _PREVIOUS_UNRAISABLEHOOK, _SIGINTS, _exit_status, _exit_without_finalizers, _interrupted,
    _on_sigint, _on_unraisable, _quiet_after_interrupt,
)
from workbench.cli.options import _Parser
from workbench.cli.render import _PREVIOUS_SHOWWARNING, _WARNINGS, _format_warning, _show_warning
from workbench.cli.studies import add_parsers as add_study_parsers
from workbench.cli.studies import (
    cmd_archive, cmd_optimize, cmd_reference, cmd_refine, cmd_report, cmd_sensitivity,
)
from workbench.errors import InputError, NumericalError


def build_parser() -> argparse.ArgumentParser:
    """The ``workbench`` parser: a subcommand per command of :data:`COMMANDS`."""
    parser = _Parser(prog="workbench", description="Suspension design workbench (8-DOF full-car model).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    add_analysis_parsers(sub)
    add_study_parsers(sub)
    add_bound_parser(sub)
    return parser


COMMANDS = {"modal": cmd_modal, "evaluate": cmd_evaluate, "compare": cmd_compare, "optimize": cmd_optimize,
            "refine": cmd_refine, "archive": cmd_archive, "reference": cmd_reference, "road": cmd_road,
            "warmup": cmd_warmup, "compare-designs": cmd_compare_designs, "sweep": cmd_sweep,
            "sensitivity": cmd_sensitivity, "report": cmd_report, "bound": cmd_bound}


def run() -> None:
    """Console-script entry point: :func:`main`, then exit with its status.

    Once the command has returned, its results are complete (or its interruption handled), so
    a Ctrl-C during interpreter shutdown must not turn the exit into a crash: SIGINT is
    ignored from then on. (Not in :func:`main`, which tests call in-process.)
    """
    sys.unraisablehook = _quiet_after_interrupt
    try:
        code = main()
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt:  # in main's last bytecodes, after the command had returned
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print("workbench: interrupted after the command had finished; its outputs are complete", file=sys.stderr)
        code = 130
    if code == 130 or _SIGINTS:  # interrupted: 130, or 143 and 129 for SIGTERM and SIGHUP
        _exit_without_finalizers(code)
    sys.exit(code)


#: The library's names of parameters that the command line takes as options, as the user typed them.
CLI_NAMES = {"exposure_hours": "--exposure", "dt": "--dt", "road.dt": "--dt", "road.speed": "--speed",
             "road.duration": "--duration", "signal length": "--duration",
             "road.roughness": "--iri", "road.iri": "--iri", "realizations": "--realizations", "seed": "--seed",
             "stroke": "--stroke", "load_factor": "--load-factor", "engine": "--engine",
             "contact_threshold": "--contact-threshold"}


def _option_names(parser: argparse.ArgumentParser, command: str) -> dict[str, str]:
    """Each of a command's options by its destination, as the user types it (``road_class`` is
    ``--road-class`` for evaluate, ``--class`` for road)."""
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    return {a.dest: (a.option_strings[0] if a.option_strings else a.metavar or a.dest)
            for a in commands[command]._actions}


def _refuse_empty_values(parser: argparse.ArgumentParser, args) -> None:
    """An option given an empty value is an error (never silently its default), named as typed."""
    names = _option_names(parser, args.command)
    for dest, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, str) and not item.strip():
                raise InputError(names.get(dest, dest), item, "a non-empty value")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous_format = warnings.formatwarning
    warnings.formatwarning = _format_warning
    _WARNINGS.clear()
    _PREVIOUS_SHOWWARNING.append(warnings.showwarning)
    warnings.showwarning = _show_warning
    previous_handlers = {}
    if threading.current_thread() is threading.main_thread():
        # SIGINT as its owner left it: Python's own handler is replaced by the counting one, an ignored
        # SIGINT (a background job's, nohup's) stays ignored. SIGTERM and SIGHUP stop the command with the
        # resume message whatever SIGINT's disposition.
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous_handlers[signal.SIGINT] = signal.signal(signal.SIGINT, _on_sigint)
        previous_handlers |= {s: signal.signal(s, _on_sigint) for s in STOP_SIGNALS
                              if signal.getsignal(s) in (signal.SIG_DFL, None)}
    if previous_handlers:
        _PREVIOUS_UNRAISABLEHOOK.append(sys.unraisablehook)
        sys.unraisablehook = _on_unraisable
    _SIGINTS.clear()
    try:
        _refuse_empty_values(parser, args)
        return _exit_status(COMMANDS[args.command](args))
    except InputError as exc:
        name = CLI_NAMES.get(exc.parameter) or _option_names(parser, args.command).get(exc.parameter)
        text = str(exc) if name is None else str(InputError(name, exc.value, exc.accepted))
        print(f"workbench: error: {text}", file=sys.stderr)
        return 2
    except NumericalError as exc:
        print(f"workbench: numerical error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("workbench: interrupted", file=sys.stderr)
        return _exit_status(130)
    except Exception as exc:  # noqa: BLE001 - no traceback for CLI users
        if _interrupted(exc):  # a library that re-raised a Ctrl-C as its own error
            print("workbench: interrupted", file=sys.stderr)
            return _exit_status(130)
        if isinstance(exc, OSError) and exc.errno == 28:  # ENOSPC: the disk is full (archive or outputs)
            text = exc.strerror or str(exc)
            print(f"workbench: {text}" + ("" if "free some space" in text else
                                          "; free some space and run the same command again"), file=sys.stderr)
            return 4
        if os.environ.get("WORKBENCH_DEBUG"):
            raise
        print(f"workbench: internal error: {type(exc).__name__}: {exc} (set WORKBENCH_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1
    finally:
        warnings.formatwarning = previous_format
        warnings.showwarning = _PREVIOUS_SHOWWARNING.pop()
        if previous_handlers:
            for s, handler in previous_handlers.items():
                signal.signal(s, handler)
            sys.unraisablehook = _PREVIOUS_UNRAISABLEHOOK.pop()
