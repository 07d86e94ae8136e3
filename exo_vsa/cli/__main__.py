"""``python -m exo_vsa.cli``."""

import sys

from exo_vsa.cli import main

sys.exit(main())
