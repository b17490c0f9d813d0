"""``python -m wbimp_drake``: the ``wbimp`` command line."""

import sys

from wbimp_drake.cli import main

sys.exit(main())
