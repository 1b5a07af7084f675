"""MkDocs hooks (``mkdocs.yml``: ``hooks: [docs/hooks.py]``): the ``EnvConfig`` table and the gallery.

A page line ``<!-- envconfig-table -->`` becomes one table row per field of ``uav_threat_env.EnvConfig`` —
name, type, default and the field's docstring — grouped under the ``# --- section ---`` comments of
``uav_threat_env/config.py``. The field order and defaults come from the dataclass, the text from its source
(read with griffe, as mkdocstrings reads it), so the table cannot drift from the code; a field without a
docstring fails the build.

A page line ``<!-- gallery -->`` becomes one table per suite episode of the GIFs ``docs/gifs/SUITEK_POLICY.gif``
(suite, episode K, policy label as in the leaderboard), policies in the leaderboard's order, each captioned with
that episode's outcome in the committed benchmark runs (``docs/results``); a GIF whose episode is not in them
fails the build.

A line ``<!-- include PATH -->`` becomes the repository file PATH (``CHANGELOG.md`` and ``models/README.md``
live outside ``docs/``), its links into ``docs/`` made relative to the site.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
from pathlib import Path

import griffe

ROOT = Path(__file__).resolve().parent.parent
MARKER = "<!-- envconfig-table -->"
GALLERY = "<!-- gallery -->"
#: GIFs side by side in one gallery table.
GALLERY_COLUMNS = 4
_INCLUDE = re.compile(r"^<!-- include (\S+) -->$", re.M)
_GIF = re.compile(r"^([a-z]+)(\d+)_(.+)\.gif$")
_SECTION = re.compile(r"^\s*# --- (.+?) -{3,}\s*$")


def _cell(text: str) -> str:
    """Docstring text as one Markdown table cell: joined lines, pipes escaped."""
    return " ".join(text.split()).replace("|", "\\|")


def _default(field: dataclasses.Field) -> str:
    if field.default is not dataclasses.MISSING:
        return repr(field.default)
    return repr(field.default_factory())  # type: ignore[misc]


def envconfig_table() -> str:
    """The Markdown table of every ``EnvConfig`` field."""
    from uav_threat_env.config import EnvConfig

    module = griffe.load("uav_threat_env.config", search_paths=[str(ROOT)])
    cls = module["EnvConfig"]
    source = (ROOT / "uav_threat_env" / "config.py").read_text(encoding="utf-8").splitlines()
    sections = {i + 1: m.group(1) for i, line in enumerate(source) if (m := _SECTION.match(line))}
    rows = ["| field | type | default | meaning |", "|---|---|---|---|"]
    current = None
    for field in dataclasses.fields(EnvConfig):
        member = cls.members.get(field.name)
        if member is None or member.docstring is None:
            raise ValueError(f"EnvConfig.{field.name} has no field docstring in uav_threat_env/config.py")
        section = max((line for line in sections if line < member.lineno), default=None)
        if section is not None and sections[section] != current:
            current = sections[section]
            rows.append(f"| **{_cell(current)}** | | | |")
        rows.append(f"| `{field.name}` | `{_cell(str(member.annotation))}` | `{_cell(_default(field))}` | "
                    f"{_cell(member.docstring.value)} |")
    return "\n".join(rows)


def _gen_tables():
    """``docs/gen_tables.py`` as a module (the docs folder is not a package)."""
    spec = importlib.util.spec_from_file_location("gen_tables", ROOT / "docs" / "gen_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _outcome(row: dict) -> str:
    if row["outcome"] == "collision":
        return {"threat": "hits a threat", "obstacle": "hits an obstacle", "boundary": "leaves the map"}.get(
            row["collision"], "collision")
    return {"success": "success", "timeout": "time-out"}.get(row["outcome"], row["outcome"])


def gallery(gif_dir: Path = ROOT / "docs" / "gifs") -> str:
    """Markdown tables of the GIFs in ``gif_dir``, one per suite episode, captioned with their outcomes."""
    gen = _gen_tables()
    results = gen.load_results()
    order = {gen.label(p): i for i, p in enumerate(gen._grid(results)[0])}
    outcomes = {(gen.label(r["policy"]), r["suite"], r["episode"]): r for r in gen.load_episodes()}
    groups: dict[tuple[str, int], list[tuple[str, str]]] = {}
    for path in sorted(gif_dir.glob("*.gif")):
        match = _GIF.match(path.name)
        if match is None:
            raise ValueError(f"docs/gifs/{path.name} is not named SUITEK_POLICY.gif")
        suite, episode, policy = f"{match.group(1)}-v1", int(match.group(2)), match.group(3)
        row = outcomes.get((policy, suite, episode))
        if row is None or policy not in order:
            raise ValueError(f"docs/gifs/{path.name}: no episode {episode} of {policy} on {suite} in docs/results")
        groups.setdefault((suite, episode), []).append((policy, path.name))
    suites = list(dict.fromkeys(r["suite"] for r in results))
    out = []
    for (suite, episode), gifs in sorted(groups.items(), key=lambda g: (suites.index(g[0][0]), g[0][1])):
        gifs.sort(key=lambda g: order[g[0]])
        out.append(f"## `{suite}`, episode {episode}\n")
        for start in range(0, len(gifs), GALLERY_COLUMNS):
            row = gifs[start:start + GALLERY_COLUMNS]
            pad = [" "] * (GALLERY_COLUMNS - len(row))  # equal columns in every table
            out.append("| " + " | ".join([f"`{p}`: {_outcome(outcomes[p, suite, episode])}" for p, _ in row] + pad)
                       + " |")
            out.append("|" + "---|" * GALLERY_COLUMNS)
            out.append("| " + " | ".join([f"![{p}](gifs/{name})" for p, name in row] + pad) + " |\n")
    return '<div class="gallery" markdown>\n\n' + "\n".join(out) + "\n</div>"


def include(name: str) -> str:
    """The repository file ``name`` (e.g. ``CHANGELOG.md``) for a page at the top of the site: its links into
    ``docs/`` made relative to the site."""
    return (ROOT / name).read_text(encoding="utf-8").replace("](docs/", "](")


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the ``EnvConfig``, gallery and include markers with what they stand for."""
    markdown = _INCLUDE.sub(lambda m: include(m.group(1)), markdown)
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, envconfig_table())
    if GALLERY in markdown:
        markdown = markdown.replace(GALLERY, gallery())
    return markdown
