"""Lazy package exports (PEP 562) so the command line starts without the heavy stacks.

In: a package name and a mapping exported name -> submodule (relative to the package).
Out: a module-level ``__getattr__`` that imports the submodule on first access of the name
and caches it in the package namespace. Packages keep ``if TYPE_CHECKING:`` imports of the
same names so type checkers see the real objects.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_getattr(package: str, exports: Mapping[str, str]) -> Callable[[str], Any]:
    """The ``__getattr__`` of ``package``: ``exports[name]`` names the submodule holding it."""

    def __getattr__(name: str) -> Any:
        sub = exports.get(name)
        if sub is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{sub}"), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
