"""``python -m flatpilot.cli``: the same as the ``flatpilot`` command."""

import sys

from flatpilot.cli import main

if __name__ == "__main__":
    sys.exit(main())
