"""``tetherplan serve``: the browser front end."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..serve.app import serve

    return serve(args.cell, args.task, args.host, args.port)
