"""A griffe extension (``mkdocs.yml``: the python handler's ``extensions``) for docstrings a module completes at
import: ``UAVSuddenThreatEnv``'s class docstring gets its observation table from ``OBSERVATION_TABLE`` then, so
the API reference shows ``__doc__`` as Python has it instead of the source's placeholder."""

from __future__ import annotations

import importlib
import inspect

import griffe

#: Objects whose docstring is completed at import, by dotted path.
RUNTIME_DOCSTRINGS = ("uav_threat_env.env.UAVSuddenThreatEnv",)


class RuntimeDocstrings(griffe.Extension):
    """Replace the static docstrings of ``RUNTIME_DOCSTRINGS`` by their ``__doc__`` after import."""

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:
        for path in RUNTIME_DOCSTRINGS:
            if path.split(".")[0] != pkg.name:
                continue
            module, name = path.rsplit(".", 1)
            doc = getattr(importlib.import_module(module), name).__doc__
            obj = pkg[path.split(".", 1)[1]]
            obj.docstring = griffe.Docstring(inspect.cleandoc(doc), parent=obj)
