"""``python -m baselines.paper_figures``: see ``cli``."""

import sys

from baselines.paper_figures.cli import main

sys.exit(main())
