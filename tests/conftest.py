"""Hypothesis profiles: ``ci`` (the default) is derandomised, so every machine runs the same examples and a
failure reproduces anywhere; ``explore`` (``HYPOTHESIS_PROFILE=explore``) draws fresh random examples each
run, to look for new counterexamples (``tests/test_env_properties.py`` also scales its example budgets by
``PROPERTY_EXAMPLES_SCALE``)."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
