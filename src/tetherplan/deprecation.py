"""Names of earlier releases that still work, with a ``DeprecationWarning`` naming the new one."""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from collections.abc import Callable
from typing import Any


def renamed_attribute(old: str, new: str, since: str) -> property:
    """A read-only property ``old`` that warns and returns the attribute ``new`` (renamed in release ``since``)."""

    def read(self: Any) -> Any:
        warnings.warn(f"{type(self).__name__}.{old} is {type(self).__name__}.{new} since {since}", DeprecationWarning, stacklevel=2)
        return getattr(self, new)

    return property(read, doc=f"Release {since}'s name of :attr:`{new}` (deprecated).")


def renamed_names(module: str, renamed: dict[str, str], since: str) -> Callable[[str], Any]:
    """A module's ``__getattr__`` for names it had before release ``since``: each warns and gives its new name's
    value (``renamed``: old name -> new name)."""
    names = sys.modules[module].__dict__

    def read(name: str) -> Any:
        if name not in renamed:
            raise AttributeError(f"module {module!r} has no attribute {name!r}", name=name, obj=sys.modules[module])
        warnings.warn(f"{name} (of {module}) is {renamed[name]} since {since}", DeprecationWarning, stacklevel=2)
        return names[renamed[name]]

    return read


class RenamedPackages:
    """An import finder and loader for a package by its name before release ``since`` (``renamed``: old dotted name
    -> new one), and for its modules: each import warns, and gives the module under its new name.  Duck-typed, not
    an ``importlib.abc`` subclass: that module costs ``import tetherplan`` ~10 ms."""

    def __init__(self, renamed: dict[str, str], since: str):
        self.renamed, self.since = renamed, since

    def _new_name(self, fullname: str) -> str | None:
        for old, new in self.renamed.items():
            if fullname == old or fullname.startswith(old + "."):
                return new + fullname[len(old) :]
        return None

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        new = self._new_name(fullname)
        if new is None or importlib.util.find_spec(new) is None:
            return None  # not an old name, or one of a module that never was: the import fails under the name it gave
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = self._new_name(spec.name)
        warnings.warn(f"{spec.name} is {new} since {self.since}", DeprecationWarning, stacklevel=2)
        module = importlib.import_module(new)
        spec.loader_state = module.__spec__  # the import machinery replaces the module's spec with this one next
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing to run (the module is imported already); its own spec back, so that reload, resources and its
        relative imports see the module as what it is."""
        module.__spec__ = module.__spec__.loader_state
