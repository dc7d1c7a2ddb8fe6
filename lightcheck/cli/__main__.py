"""``python -m lightcheck.cli``."""

import sys

from . import main

sys.exit(main())
