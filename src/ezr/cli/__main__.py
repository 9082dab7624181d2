"""``python -m ezr.cli``: the ``ezr`` command."""

from ezr.cli import run

run()
