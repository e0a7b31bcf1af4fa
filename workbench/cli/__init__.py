"""Command-line interface: ``workbench <command>`` (also ``python -m workbench``).

Conventions: ``--json`` prints exactly one JSON object on stdout; progress, warnings and logs go
to stderr. Bad input (and a damaged archive) exits with status 2 and one line naming the parameter;
a numerical failure exits with status 3; a full disk with status 4, saying what was kept. No
traceback reaches the user unless ``WORKBENCH_DEBUG=1`` is set.

The package: :mod:`~workbench.cli.options` (the options shared by commands and their parsing into
the library's inputs), :mod:`~workbench.cli.analyses` and :mod:`~workbench.cli.studies` (each
command's parser and body), :mod:`~workbench.cli.render` (JSON and text from the results),
:mod:`~workbench.cli.interrupt` (Ctrl-C and stop signals) and :mod:`~workbench.cli.main` (the
parser, dispatch and exit statuses). No command imports an engine: they reach the library through
its evaluation and driver layers (``tests/test_layout.py``).
"""

from workbench.cli.interrupt import _on_unraisable
from workbench.cli.main import COMMANDS, build_parser, main, run
from workbench.cli.render import refined_cells

__all__ = ["COMMANDS", "build_parser", "main", "run", "refined_cells", "_on_unraisable"]
