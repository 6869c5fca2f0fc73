"""``python -m vis2plan``: the command line."""

import sys

from vis2plan.cli import main

sys.exit(main())
