"""The README's promises: its Python blocks run as written, every dotted name it gives exists, every file it
links exists, and it stays short."""

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)
NAMES = sorted(set(re.findall(r"\b((?:baselines|uav_threat_env)(?:\.[A-Za-z_]\w*)+)\b(?!\.\w)", README)))


def resolve(dotted: str):
    """The object a dotted name denotes: its longest importable module prefix, then attributes."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def test_readme_has_python_blocks_and_names():
    assert len(BLOCKS) >= 2
    assert "baselines.PaperSplinePolicy" in NAMES and "baselines.CandidateActionWrapper" in NAMES


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index):
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), {"__name__": "__readme__"})


@pytest.mark.parametrize("name", NAMES)
def test_readme_name_exists(name):
    assert resolve(name) is not None


def test_readme_links_name_existing_files():
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [link for link in links if "://" not in link]
    assert "docs/leaderboard.md" in local and "CHANGELOG.md" in local
    assert [link for link in local if not (ROOT / link).exists()] == []


def test_readme_reads_in_five_minutes():
    assert len(README.splitlines()) <= 250
