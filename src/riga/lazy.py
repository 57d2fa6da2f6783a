"""Names of a package that load on first use (PEP 562), so importing the package imports nothing heavy.

    __getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())

``_LAZY`` maps each exported name to the module that defines it; the first access imports that
module and keeps the value in the package's namespace.
"""

from __future__ import annotations

import importlib


def lazy_names(package: str, table: dict[str, str], namespace: dict):
    """(``__getattr__``, ``__dir__``) for ``package`` whose names ``table`` (name -> module) load on use."""

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
