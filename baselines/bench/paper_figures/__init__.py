"""Regenerate the paper's figures and Table 1 from our implementation: ``python -m baselines.bench.paper_figures``.

``cases`` computes every number (the paper presets flown and evaluated, the cluster panels, Table 1's rows),
``plots`` draws the PNGs from them, ``report`` fills ``table1.md`` and ``README.md`` from the Markdown templates
next to it, and ``cli`` is the command line that writes the requested outputs.
"""
