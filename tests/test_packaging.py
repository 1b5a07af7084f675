"""What a newcomer and a packager expect: a licence that matches the metadata, a citation file of this version,
and a constraints file that pins every dependency ``make`` installs, so a user's numbers are the README's."""

import re
from pathlib import Path

import tomllib
import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
MAKEFILE = (ROOT / "Makefile").read_text()


def _pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"constraints.txt line {line!r} is not an exact pin"
            pins[canonicalize_name(name)] = version
    return pins


def _installed_extras() -> list[str]:
    """The extras the Makefile's installs name, e.g. ``.[train,dev,video]`` and ``.[docs]``."""
    return [e for group in re.findall(r'-e "\.\[([a-z,_-]+)\]"', MAKEFILE) for e in group.split(",")]


def test_license_file_matches_the_metadata():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_citation_names_this_version_and_the_seed_paper():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0" and citation["authors"]
    assert str(citation["version"]) == PYPROJECT["project"]["version"]
    assert any("Avoiding Static and Moving Obstacles" in ref["title"] for ref in citation["references"])


def test_every_installed_dependency_is_pinned_and_allowed():
    """Each requirement of the core and of the extras ``make`` installs has an exact pin that satisfies it."""
    pins = _pins()
    extras = _installed_extras()
    requirements = [*PYPROJECT["project"]["dependencies"],
                    *(r for extra in extras for r in PYPROJECT["project"]["optional-dependencies"][extra])]
    for text in requirements:
        req = Requirement(text)
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} ({text}) is not pinned in constraints.txt: run `make lock`"
        version = pins[name].split("+")[0]
        assert req.specifier.contains(version, prereleases=True), f"{name}=={pins[name]} does not satisfy {text}"


def test_the_pinned_torch_is_the_cpu_build_the_makefile_installs():
    torch = re.search(r"TORCH\s*:=\s*torch==(\S+)", MAKEFILE).group(1)
    assert _pins()["torch"].split("+")[0] == torch
