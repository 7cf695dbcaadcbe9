"""``python -m tetherplan.cli``: the ``tetherplan`` command."""

import sys

from .parser import main

sys.exit(main())
