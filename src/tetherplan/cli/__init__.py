"""The ``tetherplan`` command line: one module per command, the parser and ``main`` in :mod:`.parser`.

Exit codes: 0 a plan was written (whatever its label) or a check passed, 1 no plan was found
or a check disagrees, 2 bad input (one line on stderr, no traceback, no output file); the
error classes and their codes are listed in :mod:`tetherplan.errors`.
"""

from .parser import build_parser, main

__all__ = ["build_parser", "main"]
