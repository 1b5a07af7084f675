"""The mutation table of ``tests/mutation_check.py`` stays in step with the code: a mutation whose line no longer
exists would be reported as "not applied" instead of testing anything."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("mutation_check", ROOT / "tests" / "mutation_check.py")
mutation_check = sys.modules.setdefault("mutation_check", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(mutation_check)


@pytest.mark.parametrize("mutation", mutation_check.MUTATIONS, ids=lambda m: f"{m.module}:{m.why}")
def test_each_mutation_changes_one_line_that_exists_once(mutation):
    text = (ROOT / mutation.path).read_text()
    assert text.count(mutation.old) == 1, f"{mutation.path}: {mutation.old!r} occurs {text.count(mutation.old)} times"
    assert mutation.new != mutation.old
    for test in mutation.tests:  # the tests that should catch it exist
        assert (ROOT / test.split("::")[0]).is_file(), test
