"""baselines/bench/paper_figures/report.py: the Markdown is filled from the templates with exactly the computed numbers,
and says what the data says."""

from __future__ import annotations

import re

import pytest

from baselines.bench.paper_figures import cases, report

TEMPLATES = ("table1.md.template", "README.md.template")


@pytest.fixture(scope="module")
def computed():
    """``cases.compute_results()`` and its Table 1 rows."""
    res = cases.compute_results()
    yield res, cases.table1_rows(res)
    for r in res.values():
        r.env.close()


@pytest.fixture(scope="module")
def results(computed):
    return computed[0]


@pytest.fixture(scope="module")
def rows(computed):
    return computed[1]


class Recording(report.Template):
    """A template that records the keys every fragment is filled with."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.keys: dict[str, set[str]] = {}

    def fill(self, fragment, **values):
        self.keys.setdefault(fragment, set()).update(values)
        return super().fill(fragment, **values)


def _render(filename, results, rows, template):
    if filename == "table1.md.template":
        return report.table1_markdown(rows, template)
    return report.readme_markdown(results, rows, template)


def _table(text: str, header_start: str) -> list[list[str]]:
    """Rows (cells stripped) of the Markdown table whose header line starts with ``header_start``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    out = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        out.append([c.strip() for c in line.strip("|").split("|")])
    return out


def _r(cell: str) -> int:
    m = re.fullmatch(r"r(\d+)", cell)
    assert m, f"not a candidate r_i: {cell!r}"
    return int(m.group(1))


# ------------------------------------------------------------------------------------------ templates
@pytest.mark.parametrize("filename", TEMPLATES)
def test_template_placeholders_are_exactly_the_computed_keys(filename, results, rows):
    """Every fragment is filled, each with exactly its placeholders: no number missing, none unused."""
    template = Recording.load(filename)
    text = _render(filename, results, rows, template)
    assert template.keys == {name: template.placeholders(name) for name in template.fragments}
    assert "${" not in text


def test_fill_refuses_missing_and_unused_values():
    t = report.Template("Page ${a}.\n<!-- fragment: item -->\n* ${b} and ${c}\n")
    assert t.fill("item", b=1, c="x") == "* 1 and x"
    with pytest.raises(KeyError, match="no value for \\['c'\\]"):
        t.fill("item", b=1)
    with pytest.raises(KeyError, match="no placeholder for \\['d'\\]"):
        t.fill("item", b=1, c=2, d=3)
    assert t.page(a=2) == "Page 2.\n"


def test_page_refuses_a_fragment_never_filled():
    t = report.Template("Page.\n\n<!-- fragment: lost -->\nnever used\n")
    with pytest.raises(KeyError, match="lost"):
        t.page()


@pytest.mark.parametrize("text", ["Costs $5.\n", "A\n<!-- fragment: x -->\n1\n<!-- fragment: x -->\n2\n"])
def test_malformed_templates_are_refused(text):
    with pytest.raises(ValueError):
        report.Template(text)


# --------------------------------------------------------------------------------------------- Table 1
def test_table1_has_the_eight_cases_with_consistent_indices(results, rows):
    text = report.table1_markdown(rows)
    table = _table(text, "| case | Fig. 8 case")
    assert [r[0] for r in table] == list("abcdefgh")
    for row, case in zip(table, cases.DYNAMIC_CASES, strict=True):
        n = int(row[3])
        assert n == case.n and row[4] == ("left" if case.side > 0 else "right")
        without, current, predicted = _r(row[5]), _r(row[6]), _r(row[8])
        for r in (without, current, predicted):
            assert 1 <= r <= n
        assert row[7] == ("yes" if current != without else "no")
        assert row[9] == ("yes" if predicted != without else "no")
        res = results[case.key]
        assert current == cases.r_index(res.with_["current"].index, n)
        assert predicted == cases.r_index(res.with_["predicted"].index, n)
        assert without == cases.r_index(results[case.static_key].without.index, n)
    changed = sum(r[7] == "yes" for r in table)
    readme = report.readme_markdown(results, rows)
    m = re.search(r"changed the optimal path in (\d) of 8 cases with the paper's R and in (\d) of 8", readme)
    assert m and int(m.group(1)) == changed and int(m.group(2)) == sum(r[9] == "yes" for r in table)


def test_table1_second_table_reports_the_flights(results, rows):
    table = _table(report.table1_markdown(rows), "| case | without | paper R")
    assert len(table) == 8
    for row, case in zip(table, cases.DYNAMIC_CASES, strict=True):
        for variant, col in (("current", 4), ("predicted", 7)):
            assert float(row[col]) == pytest.approx(results[case.key].flights[variant].min_gap_moving, abs=0.006)


# ---------------------------------------------------------------------------------------------- README
def test_readme_states_this_runs_decision_moment(results, rows):
    readme = report.readme_markdown(results, rows)
    view = results["1"].view
    assert f"(map 1: t = {view.time:.1f} s at ({view.uav_position[0]:.1f}, {view.uav_position[1]:.1f}) m" in readme
    assert "## Where our numbers differ from the paper and why" in readme
