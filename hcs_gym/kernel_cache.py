"""Keep numba's on-disk cache honest for kernels that inline code or constants from other files.

Numba's cache (``cache=True``) watches only the file that defines a cached function; a kernel that
inlines functions or freezes constants from another module would silently reuse stale machine code
after that module changed. Numba's cache key does include the values a function captures in its
closure, so kernels that depend on other files are built by a factory that captures
:func:`sources_fingerprint` of their module: a hash of every project module the module imports,
directly or through them (derived from the import statements, so the list never goes stale).
"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_PROJECT_PACKAGE = "hcs_gym"


def _source_file(module: str) -> Path | None:
    """Source file of a module of the project (a package's ``__init__.py``), or None if there is none."""
    base = _PACKAGE_ROOT.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_modules(module: str) -> set[str]:
    """Project modules named by the import statements of ``module`` (anywhere in its source)."""
    path = _source_file(module)
    if path is None:
        return set()
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = module.split(".") if is_package else module.split(".")[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                prefix = ".".join([*parts, *([node.module] if node.module else [])])
            else:
                prefix = node.module or ""
            names = [prefix] + [f"{prefix}.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            while name and _source_file(name) is None:
                name = name.rpartition(".")[0]
            if name.split(".")[0] == _PROJECT_PACKAGE and name != _PROJECT_PACKAGE:
                found.add(name)
    found.discard(module)
    return found


@functools.cache
def kernel_dependencies(module: str) -> tuple[str, ...]:
    """Project modules ``module`` imports, directly or through them, sorted (``module`` itself excluded)."""
    seen: set[str] = set()
    pending = [module]
    while pending:
        for name in _imported_modules(pending.pop()):
            if name not in seen and name != module:
                seen.add(name)
                pending.append(name)
    return tuple(sorted(seen))


@functools.cache
def sources_fingerprint(module: str) -> int:
    """Non-negative 56-bit hash of the sources of :func:`kernel_dependencies` of ``module``."""
    digest = hashlib.sha256()
    for name in kernel_dependencies(module):
        path = _source_file(name)
        digest.update(name.encode())
        digest.update(b"" if path is None else path.read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")
