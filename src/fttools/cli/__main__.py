"""``python -m fttools.cli`` runs the command line (as ``python -m fttools`` does)."""

import sys

from fttools.cli import main

sys.exit(main())
