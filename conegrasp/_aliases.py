"""Old module paths, kept importable after the package was reorganised.

``import conegrasp.search`` (and ``from conegrasp.tolerance import
solve_problem2``, …) keep working: each old path below resolves to the
module that now holds the same content. A one-to-one rename returns *that very
module* (so ``conegrasp.search is conegrasp.problem1``); a module whose content
was split (``bounds``) is a read-only view of the public names of its parts.

New code should import the new paths; these aliases exist for users' scripts.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types

#: old module path → new module path(s)
ALIASES: dict[str, tuple[str, ...]] = {
    "conegrasp.contacts": ("conegrasp.cones.models", "conegrasp.cones.margin"),
    "conegrasp.margins": ("conegrasp.cones.margin",),
    "conegrasp.conic": ("conegrasp.cones.conic",),
    "conegrasp.linearized": ("conegrasp.cones.linearized",),
    "conegrasp.tolerances": ("conegrasp.numerics",),
    "conegrasp.linalg": ("conegrasp.numerics",),
    "conegrasp.threads": ("conegrasp.numerics",),
    "conegrasp.problem": ("conegrasp.uncertain",),
    "conegrasp.search": ("conegrasp.problem1",),
    "conegrasp.sampler": ("conegrasp.problem1.sample",),
    "conegrasp.bounds": ("conegrasp.problem1.global_", "conegrasp.problem2"),
    "conegrasp.tolerance": ("conegrasp.problem2",),
    "conegrasp.examples": ("conegrasp.data.examples",),
    "conegrasp.meshes": ("conegrasp.data.test_objects",),
    "conegrasp.reproduce": ("conegrasp.report.reproduce",),
    "conegrasp.plot": ("conegrasp.report.plots",),
    "conegrasp.bench": ("conegrasp.report.bench",),
    "conegrasp.view": ("conegrasp.report.view",),
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, targets: tuple[str, ...]):
        self.targets = targets
        self.spec = None

    def create_module(self, spec):
        mods = [importlib.import_module(t) for t in self.targets]
        if len(mods) == 1:
            self.spec = mods[0].__spec__  # the import system overwrites __spec__: restored below
            return mods[0]
        view = types.ModuleType(spec.name, f"Alias of {', '.join(self.targets)}.")
        for m in reversed(mods):  # the first target wins on a clash
            names = getattr(m, "__all__", None) or [n for n in vars(m) if not n.startswith("_")]
            view.__dict__.update({n: getattr(m, n) for n in names})
        return view

    def exec_module(self, module):
        if len(self.targets) == 1:
            module.__spec__ = self.spec


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        targets = ALIASES.get(fullname)
        if targets is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(targets))


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
