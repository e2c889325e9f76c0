"""The house grouped by concern: data flows one way through the package's layers, no
module imports another that imports it back, and every module path written in a string
resolves."""

import ast
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

import pneumadrive as pn

SRC = Path(pn.__file__).parent

#: the package's parts from the ground up: a part imports only parts of lower layers or
#: of its own (CONTRIBUTING.md, "Where things live")
LAYERS = (
    {"errors", "_version", "units", "layout", "_roots", "spare"},
    {"plugins", "jit", "io"},
    {"params", "trajectory"},
    {"results"},
    {"plant", "faults", "sensing"},
    {"control"},
    {"engine"},
    {"experiments"},
    {"fmi", "calibration", "cexport"},
    {"cli", "__main__"},
)
LAYER = {part: i for i, parts in enumerate(LAYERS) for part in parts}


def _spec(name: str):
    try:
        return importlib.util.find_spec(name)
    except ModuleNotFoundError:  # a parent is a module, not a package
        return None


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        yield name, path


def _imports(path: Path, *, top_level_only: bool):
    """The pneumadrive modules ``path`` imports (at its top level only, or anywhere)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 \
                and node.module.startswith("pneumadrive"):
            yield node.module, node.lineno
            for alias in node.names:  # ``from pneumadrive.x import module``
                full = f"{node.module}.{alias.name}"
                if _spec(full) is not None:
                    yield full, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("pneumadrive."):
                    yield alias.name, node.lineno


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_part_of_the_package_has_a_layer():
    parts = {_part(name) for name, _ in _modules()} - {"__init__", "data"}
    assert parts == set(LAYER)


def test_no_part_imports_one_above_it():
    up = []
    for name, path in _modules():
        if _part(name) == "__init__":
            continue  # the public names, loaded lazily from everywhere
        for target, line in _imports(path, top_level_only=False):
            if _part(target) in ("__init__",):
                continue
            if LAYER[_part(target)] > LAYER[_part(name)]:
                up.append(f"{path.relative_to(SRC)}:{line} imports {target}")
    assert up == []


def test_no_module_imports_itself_back_at_import_time():
    graph = {name: {t for t, _ in _imports(path, top_level_only=True) if t != name}
             for name, path in _modules()}
    # a package's module also runs its package's __init__: follow it
    seen, circles = set(), []

    def visit(node, stack):
        if node in stack:
            circles.append(stack[stack.index(node):] + [node])
            return
        if node in seen:
            return
        seen.add(node)
        for nxt in sorted(graph.get(node, ())):
            visit(nxt, stack + [node])

    for name in sorted(graph):
        visit(name, [])
    assert circles == []


# module paths written in strings: dotted names beginning with pneumadrive.
_DOTTED = re.compile(r"""["'`](pneumadrive(?:\.[A-Za-z_]\w*)+)(?::(\w+))?["'`]""")


@pytest.mark.parametrize("name, path", list(_modules()), ids=lambda x: str(x))
def test_every_module_path_in_a_string_resolves(name, path):
    text = path.read_text(encoding="utf-8")
    stale = []
    for match in _DOTTED.finditer(text):
        dotted, attr = match.group(1), match.group(2)
        module, obj = dotted, None
        while module and _spec(module) is None:
            module, _, last = module.rpartition(".")
            obj = last if obj is None else f"{last}.{obj}"
        if not module or module == "pneumadrive" and obj and obj not in pn.__all__ \
                and _spec(f"pneumadrive.{obj.split('.')[0]}") is None:
            stale.append(dotted)
            continue
        target = importlib.import_module(module)
        for piece in ([*obj.split(".")] if obj else []) + ([attr] if attr else []):
            if not hasattr(target, piece):
                stale.append(dotted + (f":{attr}" if attr else ""))
                break
            target = getattr(target, piece)
    assert stale == []


def test_the_forked_compiles_kernels_and_the_builtin_plugins_resolve():
    from pneumadrive import plugins
    from pneumadrive.engine import ahead

    for dotted in ahead._SMALL:
        module, _, kernel = dotted.rpartition(".")
        assert callable(getattr(importlib.import_module(module), kernel))
    for module in plugins._BUILTIN:
        importlib.import_module(module)
    for role in plugins.ROLES:
        for name in plugins.available(role):
            plugin = plugins.get(role, name)
            if not plugin.module.startswith("pneumadrive."):
                continue  # a test's own plug-in from outside the package
            for role_name in plugins.ROLES[role]:
                assert callable(plugin.kernel(role_name)), (name, role_name)


def test_every_public_name_resolves_has_a_docstring_and_is_in_the_package_docstring():
    missing_doc, unlisted = [], []
    for name in pn.__all__:
        value = getattr(pn, name)
        if not (getattr(value, "__doc__", None) or "").strip():
            missing_doc.append(name)
        if f"`{name}`" not in pn.__doc__:
            unlisted.append(name)
    assert missing_doc == [] and unlisted == []
    assert sorted(pn.__all__) == sorted(set(pn.__all__))
    assert set(pn.__all__) <= set(dir(pn))
