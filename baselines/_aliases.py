"""The deprecated import paths of 0.4 (``baselines.dwa``, ``baselines.suites``, ...), kept for one release.

``ALIASES`` is the one table from each old module to its new home; an old name's submodules follow it
(``baselines.paper.cluster`` is ``baselines.planners.paper.cluster``). ``AliasFinder``, installed first on
``sys.meta_path`` by ``baselines/__init__.py``, answers an import of an old name with the new module itself
(the same object, so module state is not duplicated) and a ``DeprecationWarning`` naming the new path, once per
process. ``python -m`` on an old name runs the new module's code.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings

#: Old module -> new module, for one release (removed in 0.6).
ALIASES = {
    "baselines.control": "baselines.planners.control",
    "baselines.dwa": "baselines.planners.dwa",
    "baselines.paper": "baselines.planners.paper",
    "baselines.paper_multi": "baselines.planners.paper_multi",
    "baselines.paper_policy": "baselines.planners.paper_policy",
    "baselines.reactive": "baselines.planners.reactive",
    "baselines.vo": "baselines.planners.vo",
    "baselines.policies": "baselines.agents.policies",
    "baselines.sb3_policy": "baselines.agents.sb3_policy",
    "baselines.wrappers": "baselines.agents.wrappers",
    "baselines.benchmark": "baselines.bench.benchmark",
    "baselines.demo": "baselines.bench.demo",
    "baselines.journal": "baselines.bench.journal",
    "baselines.leaderboard_stats": "baselines.bench.leaderboard_stats",
    "baselines.oracle": "baselines.bench.oracle",
    "baselines.paper_figures": "baselines.bench.paper_figures",
    "baselines.ray_backend": "baselines.bench.ray_backend",
    "baselines.record": "baselines.bench.record",
    "baselines.stats": "baselines.bench.stats",
    "baselines.suites": "baselines.bench.suites",
}


def new_name(old: str) -> str | None:
    """The new dotted name of the deprecated module ``old`` (or of one of its submodules), or None."""
    parts = old.split(".")
    for end in range(len(parts), 1, -1):
        prefix = ".".join(parts[:end])
        if prefix in ALIASES:
            return ALIASES[prefix] + old[len(prefix):]
    return None


def _caller_stacklevel() -> int:
    """The ``stacklevel`` (for a warning from ``exec_module``) of the code that imported the old name: the first
    frame outside this module and importlib (``warnings`` itself passes over importlib's bootstrap frames)."""
    frame, level = sys._getframe(2), 1
    while frame is not None:
        name = frame.f_code.co_filename
        if not ("importlib" in name and "_bootstrap" in name):
            level += 1
            if name != __file__ and "importlib" not in name:
                break
        frame = frame.f_back
    return level


def _message(old: str, new: str) -> str:
    return f"{old} is deprecated and will be removed in 0.6; import {new} instead"


class _AliasLoader(importlib.abc.Loader):
    """Puts the new module in ``sys.modules`` under the old name; ``get_code`` serves ``python -m``."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec):
        return None  # a placeholder, replaced by the new module in exec_module

    def exec_module(self, module) -> None:
        old = module.__spec__.name
        warnings.warn(_message(old, self.new), DeprecationWarning, stacklevel=_caller_stacklevel())
        sys.modules[old] = importlib.import_module(self.new)

    def get_code(self, fullname: str):
        """The new module's code, for ``runpy`` (``python -m OLD``), with the warning shown as ``__main__``'s."""
        import multiprocessing

        # not again in each spawned worker, which reruns the main module (named before it does)
        if multiprocessing.current_process().name == "MainProcess":
            old, new = fullname.removesuffix(".__main__"), self.new.removesuffix(".__main__")
            warnings.warn_explicit(f"python -m {old} is deprecated and will be removed in 0.6; run python -m {new} "
                                   "instead", DeprecationWarning, "<command line>", 0, module="__main__")
        spec = importlib.util.find_spec(self.new)
        return spec.loader.get_code(self.new)


class AliasFinder(importlib.abc.MetaPathFinder):
    """Finds the deprecated names of ``ALIASES`` (and their submodules); every other name is left to the next
    finder."""

    def find_spec(self, fullname, path=None, target=None):
        new = new_name(fullname) if fullname.startswith("baselines.") else None
        if new is None:
            return None
        real = importlib.util.find_spec(new)
        if real is None:
            return None
        spec = importlib.machinery.ModuleSpec(fullname, _AliasLoader(new), origin=real.origin,
                                              is_package=real.submodule_search_locations is not None)
        if real.submodule_search_locations is not None:
            spec.submodule_search_locations = list(real.submodule_search_locations)
        return spec


def install() -> None:
    """Put one ``AliasFinder`` first on ``sys.meta_path`` (idempotent)."""
    if not any(isinstance(finder, AliasFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, AliasFinder())
