"""The 0.4 module paths (``baselines.dwa``, ``baselines.suites``, ...) still work for one release: each imports
as the same module object as its new path, with one ``DeprecationWarning`` naming that path; ``python -m`` on
an old name runs the new module; pickles that name an old module load. The repository itself uses none."""

import importlib
import json
import pickle
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import baselines
from baselines._aliases import ALIASES, new_name

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("old", sorted(ALIASES))
def test_an_old_name_is_the_new_module_and_warns_once_naming_it(old, monkeypatch):
    new = ALIASES[old]
    monkeypatch.delitem(sys.modules, old, raising=False)  # as in a fresh process
    monkeypatch.delattr(baselines, old.rpartition(".")[2], raising=False)
    with pytest.warns(DeprecationWarning) as caught:
        module = importlib.import_module(old)
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert messages == [f"{old} is deprecated and will be removed in 0.6; import {new} instead"]
    assert module is importlib.import_module(new)
    assert module.__name__ == new and module.__spec__.name == new  # pickles and ``-m`` see the new path
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert importlib.import_module(old) is module  # once: the second import is quiet


def test_new_name_maps_submodules_and_only_whole_names():
    assert new_name("baselines.paper.cluster") == "baselines.planners.paper.cluster"
    assert new_name("baselines.paper_multi") == "baselines.planners.paper_multi"
    assert new_name("baselines.paper_figures.cli") == "baselines.bench.paper_figures.cli"
    assert new_name("baselines.papers") is None
    assert new_name("baselines.planners.dwa") is None
    assert new_name("baselines") is None


def test_every_import_form_works_in_a_fresh_process():
    script = """
import json, warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    import baselines.suites
    from baselines.dwa import DynamicWindowPolicy
    from baselines import vo
    import baselines.paper.cluster
    from baselines.paper import ClusterPilot
import baselines.bench.suites, baselines.planners.dwa, baselines.planners.vo, baselines.planners.paper.cluster
import baselines.planners.paper
print(json.dumps({
    "same_suites": baselines.suites is baselines.bench.suites,
    "same_class": DynamicWindowPolicy is baselines.planners.dwa.DynamicWindowPolicy,
    "same_vo": vo is baselines.planners.vo,
    "same_cluster": baselines.paper.cluster is baselines.planners.paper.cluster,
    "same_pilot": ClusterPilot is baselines.planners.paper.ClusterPilot,
    "warnings": sorted(str(w.message).split()[0] for w in caught if w.category is DeprecationWarning),
    "where": sorted({w.filename for w in caught if w.category is DeprecationWarning}),
}))
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    assert {k: v for k, v in found.items() if k.startswith("same_")} == dict.fromkeys(
        ("same_suites", "same_class", "same_vo", "same_cluster", "same_pilot"), True)
    assert found["warnings"] == ["baselines.dwa", "baselines.paper", "baselines.paper.cluster", "baselines.suites",
                                 "baselines.vo"]
    assert found["where"] == ["<string>"]  # each warning points at the line that imported the old name


@pytest.mark.parametrize("old, new, usage", [
    ("baselines.benchmark", "baselines.bench.benchmark", "usage: uav-threat-bench"),
    ("baselines.oracle", "baselines.bench.oracle", "usage: python -m baselines.bench.oracle"),
    ("baselines.paper_figures", "baselines.bench.paper_figures", "usage: python -m baselines.bench.paper_figures"),
])
def test_python_m_on_an_old_name_runs_the_new_module(old, new, usage):
    done = subprocess.run([sys.executable, "-m", old, "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(usage)
    assert f"DeprecationWarning: python -m {old} is deprecated and will be removed in 0.6; run python -m {new} " \
           "instead" in done.stderr
    assert done.stderr.count("DeprecationWarning") == 1  # the modules it runs use the new paths


def test_a_pickle_naming_an_old_module_loads_and_new_pickles_name_the_new_one(monkeypatch):
    from baselines.bench import suites

    monkeypatch.delitem(sys.modules, "baselines.suites", raising=False)
    monkeypatch.delattr(baselines, "suites", raising=False)
    old = b"cbaselines.suites\nget_suite\n."  # protocol 0: a global by module and name, as 0.4 wrote it
    with pytest.warns(DeprecationWarning, match="import baselines.bench.suites instead"):
        assert pickle.loads(old) is suites.get_suite
    assert pickle.dumps(suites.get_suite, protocol=0) == b"cbaselines.bench.suites\nget_suite\np0\n."


def test_an_unknown_name_is_still_an_import_error():
    with pytest.raises(ModuleNotFoundError, match="baselines.nothing"):
        importlib.import_module("baselines.nothing")


def test_the_repository_uses_no_deprecated_path():
    names = "|".join(sorted((old.partition(".")[2] for old in ALIASES), key=len, reverse=True))
    dotted = re.compile(rf"(?<![\w.])baselines\.({names})(?!\w)")
    slashed = re.compile(rf"(?<![\w/.])baselines/({names})(?:\.py|/)")
    from_import = re.compile(rf"from baselines import .*\b({names})\b")
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    own = {"CHANGELOG.md", "baselines/_aliases.py", "tests/test_aliases.py"}  # history, the table, this test
    bad = []
    for name in files:
        path = ROOT / name
        if name in own or path.suffix not in {".py", ".md", ".toml", ".yml", ".yaml",
                                                                           ".cff", ""} or not path.is_file():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if dotted.search(line) or slashed.search(line) or from_import.search(line):
                bad.append(f"{name}:{number}: {line.strip()}")
    assert not bad, "\n".join(bad)
