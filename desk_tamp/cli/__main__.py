"""``python -m desk_tamp.cli``: the ``desk-tamp`` console script."""

import sys

from desk_tamp.cli import main

sys.exit(main())
