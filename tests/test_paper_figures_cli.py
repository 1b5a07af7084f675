"""baselines/bench/paper_figures/cli.py: the command writes every figure, Table 1 and the README, small and readable."""

from __future__ import annotations

import re

import numpy as np
import pytest
from PIL import Image

from baselines.bench.paper_figures import cli

MAX_PNG_BYTES = 150 * 1024
MAX_FOLDER_BYTES = 3 * 1024 * 1024


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    """One full run of the command line into a temporary folder."""
    folder = tmp_path_factory.mktemp("paper")
    assert cli.main(["--out", str(folder)]) == 0
    return folder


def _links(folder) -> set[str]:
    return set(re.findall(r"\]\(([^)]+)\)", (folder / "README.md").read_text(encoding="utf-8")))


def test_every_indexed_file_is_written_small_and_non_trivial(out):
    names = {p.name for p in out.iterdir()}
    assert names == _links(out) | {"README.md"}
    assert sum(n.endswith(".png") for n in names) == 17 and "table1.md" in names
    total = 0
    for path in out.iterdir():
        size = path.stat().st_size
        total += size
        if path.suffix != ".png":
            continue
        assert 3_000 < size < MAX_PNG_BYTES, (path.name, size)
        with Image.open(path) as im:
            assert im.format == "PNG"
            w, h = im.size
            assert w >= 400 and h >= 250, (path.name, im.size)
            rgb = np.asarray(im.convert("RGB")).reshape(-1, 3)
        colours, counts = np.unique(rgb, axis=0, return_counts=True)
        assert len(colours) >= 8, (path.name, len(colours))
        assert counts.max() < 0.97 * len(rgb), f"{path.name} is almost a single colour"
    assert total < MAX_FOLDER_BYTES


def test_readme_indexes_every_file_and_its_links_resolve(out):
    assert _links(out) == {p.name for p in out.iterdir() if p.name != "README.md"}
    assert "## Where our numbers differ from the paper and why" in (out / "README.md").read_text(encoding="utf-8")


def test_only_writes_the_named_outputs_deterministically(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        assert cli.main(["--out", str(folder), "--only", "fig10a,fig05"]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert names == ["fig05_rotated_semiclosed.png", "fig10a_example.png"]
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_only_rejects_unknown_names(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--only", "fig10a,fig99"])
    err = capsys.readouterr().err
    assert "fig99" in err and "table1" in err
