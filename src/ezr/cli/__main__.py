"""``python -m ezr.cli``: the ``ezr`` command."""

import sys

from ezr.cli import main

sys.exit(main())
