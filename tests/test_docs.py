"""The documentation site: ``mkdocs build --strict`` (warnings are errors) builds every page, the generated
``EnvConfig`` table and API reference hold what the code holds, and the Python blocks of the guides run."""

from __future__ import annotations

import atexit
import dataclasses
import functools
import html
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from uav_threat_env import EnvConfig

ROOT = Path(__file__).resolve().parent.parent
#: Guides whose Python blocks are run as written.
RUNNABLE = ("getting-started.md", "environment.md")


@functools.lru_cache(maxsize=1)
def build_site() -> tuple[Path, str]:
    """Build the site once per test process with ``mkdocs build --strict`` into a temporary folder; its path
    and mkdocs's output. The folder is removed when the process ends."""
    out = Path(tempfile.mkdtemp(prefix="uav-docs-"))
    atexit.register(shutil.rmtree, out, ignore_errors=True)
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "PYTHONPATH": path}
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out / "site")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    output = run.stdout + run.stderr
    assert run.returncode == 0, f"mkdocs build --strict failed:\n{output[-4000:]}"
    return out / "site", output


def page_text(relative: str) -> str:
    """The visible text of a built page (tags dropped, entities decoded, whitespace collapsed)."""
    raw = (build_site()[0] / relative).read_text(encoding="utf-8")
    raw = re.sub(r"<(script|style)\b.*?</\1>", " ", raw, flags=re.S)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", raw)).split())


def test_site_builds_strict_with_no_warning():
    site, output = build_site()
    assert "WARNING" not in output, output
    for page in ("index.html", "environment/index.html", "leaderboard/index.html", "gallery/index.html",
                 "planners/reading/index.html", "paper/index.html", "api/env/index.html", "api/baselines/index.html",
                 "api/train/index.html", "changelog/index.html", "models/index.html", "notes/rl-0.4/index.html"):
        assert (site / page).is_file(), page


def test_envconfig_table_has_every_field_with_its_default_and_docstring():
    text = page_text("environment/index.html")
    squeezed = "".join(text.split())
    source = (ROOT / "uav_threat_env" / "config.py").read_text(encoding="utf-8")
    for field in dataclasses.fields(EnvConfig):
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        assert f"{field.name} " in text and repr(default) in text, field.name
        # the first words of the field's docstring, as written in config.py
        doc = re.search(rf"\n    {field.name}: [^\n]*\n    \"\"\"(.*?)\"\"\"", source, flags=re.S)
        assert doc is not None, field.name
        assert "".join(doc.group(1).split()[:6]).replace("``", "") in squeezed, field.name


def test_envconfig_table_fails_on_a_field_without_docstring(monkeypatch):
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import hooks
    finally:
        sys.path.remove(str(ROOT / "docs"))
    import griffe

    real_load = griffe.load

    def load_without_docstring(*args, **kwargs):
        module = real_load(*args, **kwargs)
        module["EnvConfig"].members["dt"].docstring = None
        return module

    assert "| `dt` |" in hooks.envconfig_table()
    monkeypatch.setattr(hooks.griffe, "load", load_without_docstring)
    with pytest.raises(ValueError, match="EnvConfig.dt has no field docstring"):
        hooks.envconfig_table()


def test_api_reference_and_reading_of_the_paper_come_from_the_docstrings():
    import baselines.planners.paper
    import uav_threat_env.env

    env_page = page_text("api/env/index.html")
    assert "UAVSuddenThreatEnv" in env_page
    # the class docstring as Python formats it at import (its observation table filled in)
    assert "Observation Space" in env_page and "{observation_table}" not in env_page
    assert uav_threat_env.env.UAVSuddenThreatEnv.__doc__ is not None
    reading = page_text("planners/reading/index.html")
    section = " ".join(baselines.planners.paper.__doc__.split("Where we read the paper")[1].split())
    for sentence in ("outside is unsafe", "Gauss-Legendre"):
        assert sentence in section and sentence in reading


def test_changelog_and_models_pages_hold_the_root_files():
    changelog = page_text("changelog/index.html")
    for heading in re.findall(r"^## (.+)$", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8"), flags=re.M):
        assert html.unescape(heading) in changelog, heading
    models = page_text("models/index.html")
    first = next(line for line in (ROOT / "models" / "README.md").read_text(encoding="utf-8").splitlines()
                 if line.startswith("# "))
    assert first[2:].replace("`", "") in models


BLOCKS = [(page, i, code) for page in RUNNABLE
          for i, code in enumerate(re.findall(r"```python\n(.*?)```", (ROOT / "docs" / page).read_text("utf-8"), re.S))]


@pytest.mark.parametrize(("page", "index", "code"), BLOCKS, ids=[f"{p}-{i}" for p, i, _ in BLOCKS])
def test_guide_python_block_runs(page, index, code):
    exec(compile(code, f"docs/{page} python block {index}", "exec"), {"__name__": "__docs__"})


def test_guides_have_python_blocks():
    assert {page for page, _, _ in BLOCKS} == set(RUNNABLE)


def test_gallery_shows_every_gif_with_its_outcome():
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import gen_tables
    finally:
        sys.path.remove(str(ROOT / "docs"))
    outcomes = {(gen_tables.label(e["policy"]), e["suite"], e["episode"]): e for e in gen_tables.load_episodes()}
    page = (build_site()[0] / "gallery" / "index.html").read_text(encoding="utf-8")
    text = page_text("gallery/index.html")
    gifs = sorted((ROOT / "docs" / "gifs").glob("*.gif"))
    assert len(gifs) >= 7
    for gif in gifs:
        suite, episode, policy = re.fullmatch(r"([a-z]+)(\d+)_(.+)\.gif", gif.name).groups()
        assert f'src="../gifs/{gif.name}"' in page, gif.name
        row = outcomes[policy, f"{suite}-v1", int(episode)]
        caption = {"success": "success", "timeout": "time-out"}.get(row["outcome"]) or \
            {"threat": "hits a threat", "obstacle": "hits an obstacle", "boundary": "leaves the map"}[row["collision"]]
        assert f"{policy} : {caption}" in text, (gif.name, caption)
