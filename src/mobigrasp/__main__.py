"""``python -m mobigrasp`` runs the ``mobigrasp`` command."""

import sys

from mobigrasp.cli.main import main

sys.exit(main())
