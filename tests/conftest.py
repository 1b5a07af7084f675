"""Hypothesis profiles: ``ci`` (the default) is derandomised, so every machine runs the same examples and a
failure reproduces anywhere; ``explore`` (``HYPOTHESIS_PROFILE=explore``) draws fresh random examples each
run, to look for new counterexamples (``tests/test_env_properties.py`` also scales its example budgets by
``PROPERTY_EXAMPLES_SCALE``); ``mutation`` is ``ci`` without shrinking, for ``tests/mutation_check.py``."""

import os

from hypothesis import Phase, settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.register_profile("mutation", derandomize=True, deadline=None, phases=[Phase.explicit, Phase.generate])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
