"""``python -m lightcheck``: the command line (:mod:`lightcheck.cli`)."""

import sys

from lightcheck.cli import main

sys.exit(main())
