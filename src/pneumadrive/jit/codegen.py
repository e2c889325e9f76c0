"""Modules written from a template for a set of plug-ins, and cached by numba.

numba compiles a function for the globals it finds in its module, and caches it on disk
keyed by the module's file. So that a compiled loop calls the chosen plug-ins directly
(no branch on a law code) and still caches, each combination of plug-ins gets a module
of its own: the text of a template with its marked blocks (``# <name>`` ... ``# </name>``)
replaced, typically by the imports of the plug-ins' kernels under their role's names
(:data:`pneumadrive.plugins.ROLES`).

The modules are written into pneumadrive's cache folder (named after the package's source,
see :mod:`pneumadrive.jit.dispatcher`); a module's name is a hash of its text and of its
plug-ins' source files, so an edited plug-in, even one outside the package, never runs
stale; the name begins with the module's kind and its plug-ins' names
(``pneumadrive_loop_stick_iso6358_polytropic_linearising_paper_<hash>``), so a
traceback or a typing error that points into one says which it is.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import sys
from pathlib import Path

from pneumadrive.jit.cache import cache_dir
from pneumadrive.plugins import ROLES, PlugIn


def fill(text: str, block: str, lines: list[str]) -> str:
    """The template text with the block ``# <block>`` ... ``# </block>`` replaced."""
    start, end = f"# <{block}>\n", f"# </{block}>\n"
    i, j = text.index(start), text.index(end)
    return text[:i] + "\n".join(lines) + "\n" + text[j + len(end):]


def plugin_imports(plugins: list[PlugIn]) -> list[str]:
    """Import lines binding each plug-in's kernels to its role's names."""
    lines = []
    for p in plugins:
        for role_name in ROLES[p.role]:
            lines.append(f"from {p.module} import {p.kernels[role_name]} as {role_name}")
    return lines


def _source_digest(plugins: list[PlugIn]) -> str:
    h = hashlib.sha256()
    for p in plugins:
        spec = importlib.util.find_spec(p.module)
        if spec is not None and spec.origin and os.path.exists(spec.origin):
            h.update(Path(spec.origin).read_bytes())
    return h.hexdigest()


def _folder() -> Path:
    """Where generated modules go: beside the numba cache, or a temporary folder."""
    base = Path(cache_dir()) / "generated"
    base.mkdir(parents=True, exist_ok=True)
    return base


_SEEN: set[tuple[str, str]] = set()

#: the generated modules this process loaded, by name: their files (``warmup --show``)
LOADED: dict[str, Path] = {}
#: the names of the generated modules asked for, in order (``warmup --show``)
USED: list[str] = []


def traced(build):
    """``build`` (a cached function returning a generated module) noting in :data:`USED`
    each module it hands out, cached or not."""
    import functools

    @functools.wraps(build)
    def wrapper(*args, **kwargs):
        module = build(*args, **kwargs)
        USED.append(module.__name__)
        return module
    return wrapper


def is_cached(module, function: str) -> bool:
    """Whether numba's disk cache holds ``function`` of a generated module (if not, its
    first call compiles it: seconds). A yes is remembered for the process (a cache entry
    is not removed under a running process; the search costs 0.5 ms)."""
    key = (module.__name__, function)
    if key in _SEEN:
        return True
    base = Path(cache_dir())
    found = base.is_dir() and any(base.glob(f"**/{module.__name__}.{function}-*.nbi"))
    if found:
        _SEEN.add(key)
    return found


def load(kind: str, text: str, plugins: list[PlugIn]):
    """Write (once) and import the module of ``text``, generated for ``plugins``."""
    digest = hashlib.sha256((text + _source_digest(plugins)).encode()).hexdigest()[:12]
    readable = "_".join(re.sub(r"\W", "_", p.name) for p in plugins)
    name = f"pneumadrive_{kind}_{readable}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    path = _folder() / f"{name}.py"
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        # written whole, then renamed: a reader never sees half a module
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    LOADED[name] = path
    return module
