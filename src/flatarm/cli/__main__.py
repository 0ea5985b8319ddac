"""``python -m flatarm.cli``: the console script."""

import sys

from . import main

sys.exit(main())
