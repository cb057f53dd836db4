"""``python -m dualgf``."""

import sys

from dualgf.cli import main

sys.exit(main())
