"""baselines/paper_figures.py: the regenerated figures and Table 1 exist, are readable and say what the data says."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from PIL import Image

from baselines import paper
from baselines import paper_figures as pf

MAX_PNG_BYTES = 150 * 1024
MAX_FOLDER_BYTES = 3 * 1024 * 1024


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    """One full run of the command line into a temporary folder."""
    folder = tmp_path_factory.mktemp("paper")
    assert pf.main(["--out", str(folder)]) == 0
    return folder


@pytest.fixture(scope="module")
def results():
    res = pf.compute_results()
    yield res
    for r in res.values():
        r.env.close()


def _table(text: str, header_start: str) -> list[list[str]]:
    """Rows (cells stripped) of the Markdown table whose header line starts with ``header_start``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def _r(cell: str) -> int:
    m = re.fullmatch(r"r(\d+)", cell)
    assert m, f"not a candidate r_i: {cell!r}"
    return int(m.group(1))


# --------------------------------------------------------------------------------------------- files
def test_every_indexed_file_is_written_small_and_non_trivial(out):
    expected = {name for name, _ in pf.FIGURE_INDEX} | {"README.md"}
    assert expected == {p.name for p in out.iterdir()}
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
    text = (out / "README.md").read_text(encoding="utf-8")
    links = set(re.findall(r"\]\(([^)]+)\)", text))
    assert links == {p.name for p in out.iterdir() if p.name != "README.md"}
    assert "## Where our numbers differ from the paper and why" in text


def test_only_writes_the_named_outputs_deterministically(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        assert pf.main(["--out", str(folder), "--only", "fig10a,fig05"]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert names == ["fig05_rotated_semiclosed.png", "fig10a_example.png"]
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_only_rejects_unknown_names(capsys):
    with pytest.raises(SystemExit):
        pf.main(["--only", "fig10a,fig99"])
    err = capsys.readouterr().err
    assert "fig99" in err and "table1" in err


# --------------------------------------------------------------------------------------------- Table 1
def test_table1_has_the_eight_cases_with_consistent_indices(out, results):
    text = (out / "table1.md").read_text(encoding="utf-8")
    rows = _table(text, "| case | Fig. 8 case")
    assert [r[0] for r in rows] == list("abcdefgh")
    for row, case in zip(rows, pf.DYNAMIC_CASES, strict=True):
        n = int(row[3])
        assert n == case.n and row[4] == ("left" if case.side > 0 else "right")
        without, current, predicted = _r(row[5]), _r(row[6]), _r(row[8])
        for r in (without, current, predicted):
            assert 1 <= r <= n
        assert row[7] == ("yes" if current != without else "no")
        assert row[9] == ("yes" if predicted != without else "no")
        res = results[case.key]
        assert current == pf.r_index(res.with_["current"].index, n)
        assert predicted == pf.r_index(res.with_["predicted"].index, n)
        # without = the static preset at the same instant (the moving threat removed changes nothing else)
        static = results[case.static_key].without
        assert without == pf.r_index(static.index, n)
        np.testing.assert_allclose(res.without.total, static.total)
    changed = sum(r[7] == "yes" for r in rows)
    readme = (out / "README.md").read_text(encoding="utf-8")
    m = re.search(r"changed the optimal path in (\d) of 8 cases with the paper's R and in (\d) of 8", readme)
    assert m and int(m.group(1)) == changed and int(m.group(2)) == sum(r[9] == "yes" for r in rows)


def test_table1_second_table_reports_the_flights(out, results):
    rows = _table((out / "table1.md").read_text(encoding="utf-8"), "| case | without | paper R")
    assert len(rows) == 8
    for row, case in zip(rows, pf.DYNAMIC_CASES, strict=True):
        res = results[case.key]
        for variant, col in (("current", 4), ("predicted", 7)):
            flight = res.flights[variant]
            assert float(row[col]) == pytest.approx(flight.min_gap_moving, abs=0.006)
            # the gap is the real closest approach along the flown trail
            gap = np.hypot(*(flight.trail - flight.moving).T) - flight.moving_radius - res.view.uav_radius
            assert np.nanmin(gap) == pytest.approx(flight.min_gap_moving)
            assert flight.chosen == res.with_[variant].index


# ------------------------------------------------------------------------------------------- the data
def test_fig10a_example_has_its_minimum_at_the_second_candidate():
    d = pf.fig10a_example_data()
    np.testing.assert_array_equal(d["R"], [0, 0, 0, 1, 1, 1, 1, 1, 1])
    assert d["argmin"] == 1
    assert d["f_safe"][1] < d["f_safe"][0] and d["f_safe"][1] < d["f_safe"][2]
    assert d["argmin_zero_pad"] == 0  # the edge rule is what moves it
    np.testing.assert_allclose(d["f_safe"], paper.static_safety_cost(d["R"], 0.5))


def test_numbering_runs_from_the_uavs_left(results):
    """r_1 is the largest ω: its extreme point lies left of the O -> threat line; a left threat costs r_1.."""
    for case in pf.DYNAMIC_CASES:
        ev = results[case.key].with_["current"]
        o = ev.candidates[0, 0]
        u = np.array([math.cos(ev.alpha), math.sin(ev.alpha)])
        mid = round((ev.candidates.shape[1] - 1) / paper.END_FACTOR)
        first = pf.paper_order(ev.candidates)[0, mid] - o  # r_1's extreme point
        assert u[0] * first[1] - u[1] * first[0] > 0
        f = pf.paper_order(ev.f_dynamic)
        half = case.n // 2
        near, far = (f[:half], f[half + 1:]) if case.side > 0 else (f[half + 1:], f[:half])
        assert near.max() > 0 and far.max() == 0


def test_dynamic_threat_changes_some_choices(results):
    """The paper's claim (section 5.1) on our presets, in both R variants."""
    rows = pf.table1_rows(results)
    for variant in pf.VARIANTS:
        assert 0 < sum(r[variant + "_changed"] for r in rows) < len(rows)


@pytest.mark.parametrize("n", [9, 17])
def test_cluster_plots_rotated_are_symmetric_about_the_threat(n):
    rot = pf.cluster_plot_data(n, pf.ROTATED_ALPHA, rotated=True, closed=True)
    unrot = pf.cluster_plot_data(n, pf.ROTATED_ALPHA, rotated=False, closed=True)
    assert rot.symmetry_error < 1e-9 and unrot.symmetry_error > 0.5
    for d in (rot, unrot):
        np.testing.assert_allclose(d.candidates[:, 0], np.broadcast_to(d.origin, (n, 2)), atol=1e-12)
        np.testing.assert_allclose(d.candidates[:, -1], np.broadcast_to(d.end, (n, 2)), atol=1e-9)
    # after the rotation the extreme points sit at ω on the normal through the threat centre
    normal = np.array([-math.sin(pf.ROTATED_ALPHA), math.cos(pf.ROTATED_ALPHA)])
    np.testing.assert_allclose(rot.extremes, rot.threat + np.outer(rot.omegas, normal), atol=1e-9)
    # |ω| >= r clears the threat, |ω| < r meets it
    np.testing.assert_array_equal(rot.collides, np.abs(rot.omegas) < rot.radius)
    semi = pf.cluster_plot_data(n, pf.ROTATED_ALPHA, rotated=True, closed=False)
    np.testing.assert_allclose(semi.candidates[:, -1], semi.extremes, atol=1e-12)
    assert semi.end is None


def test_unrotated_small_cluster_misses_the_threat():
    """Figs. 3a/4a: built on the horizontal, the 9-candidate cluster does not reach a threat at α = atan(2/3)."""
    assert not pf.cluster_plot_data(9, pf.ROTATED_ALPHA, rotated=False, closed=True).collides.any()
    assert pf.cluster_plot_data(17, pf.ROTATED_ALPHA, rotated=False, closed=True).collides.any()
