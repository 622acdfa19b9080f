"""``python -m predforce``: the ``predforce`` command (:func:`predforce.cli.main`)."""

from __future__ import annotations

import sys

from predforce.cli import main

if __name__ == "__main__":
    sys.exit(main())
