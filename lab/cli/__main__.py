"""``python -m lab.cli``: the ``casecoord`` command line."""

import sys

from lab.cli.main import main

sys.exit(main())
