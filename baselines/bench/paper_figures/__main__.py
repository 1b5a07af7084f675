"""``python -m baselines.bench.paper_figures``: see ``cli``."""

import sys

from baselines.bench.paper_figures.cli import main

sys.exit(main())
