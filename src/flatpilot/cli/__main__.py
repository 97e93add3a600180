"""``python -m flatpilot.cli``: the same as the ``flatpilot`` command."""

from flatpilot.cli import console

if __name__ == "__main__":
    console()
