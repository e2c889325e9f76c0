"""Plug-ins: the physics and the laws that the compiled loop is specialised for.

A plug-in fills a *role* of the loop:

========== ===========================================================================
role       what it provides (kernels named in :data:`ROLES`, all compiled with numba)
========== ===========================================================================
friction   the carriage's mechanics with its friction law: the net force, the rate of
           its internal state z, event functions, transitions, the friction force
           (plant/friction/)
flow       the flow stage q_m(u, p) of the spool at u [V] (plant/flow.py,
           plant/lapped.py)
chamber    the chambers' air: dp/dt and the temperatures' rates from the flows and the
           piston's motion (plant/chamber.py polytropic, plant/thermal.py energy balance
           with heat exchange through the walls)
law        a position law: u [V] from the measurement and the reference
           (control/laws/)
supervisor when to hold the pressures instead of tracking the position
           (control/supervisors/)
========== ===========================================================================

Each plug-in declares the slots it adds to its record (the plant's parameters for
friction, flow and chamber; its own gains and memory for a law or a supervisor) and how
to fill them. :func:`pneumadrive.engine.loop.build.loop_module` writes one module per
combination of plug-ins, which imports each plug-in's kernels under its role's names,
so that no kernel branches on a law code; numba caches it on disk.

Adding a plug-in is one module plus one :func:`register` call at its end. A plug-in
outside the package is found by its module's import: a distribution declares it in the
entry-point group ``pneumadrive.plugins`` (each entry point a module to import; loaded
the first time the registry is read), or a scenario lists it (``plugins = ["my_law",
"laws/my_law.py"]``, :func:`load_plugins`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import import_module

from pneumadrive.errors import ParameterError
from pneumadrive.layout import Slot

# the kernels each role provides, by the name the loop calls them
ROLES: dict[str, tuple[str, ...]] = {
    "friction": ("mech_force", "mech_z_rate", "mech_event", "mech_transition", "mech_friction",
                 "mech_mode_at_rest"),
    "flow": ("flow_rate",),
    "chamber": ("chamber_rates",),
    "law": ("law_command",),
    "supervisor": ("supervisor_decide",),
}


@dataclass(frozen=True)
class PlugIn:
    """One plug-in: its role, its name, the module holding its kernels.

    ``kernels`` maps each of the role's kernel names (:data:`ROLES`) to the function's
    name in ``module``. ``slots`` are the parameters it adds to the plant's record
    (plant roles) or its own constants (law, supervisor); ``pack`` fills them.
    """

    role: str
    name: str
    module: str
    kernels: dict[str, str] = field(compare=False)
    slots: tuple[Slot, ...] = ()
    pack: Callable | None = field(default=None, compare=False)
    memory: tuple[Slot, ...] = ()
    doc: str = field(default="", compare=False)
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"plug-in {self.name!r}: unknown role {self.role!r}")
        if set(self.kernels) != set(ROLES[self.role]):
            raise ValueError(f"plug-in {self.name!r}: a {self.role} provides "
                             f"{ROLES[self.role]}, got {tuple(self.kernels)}")

    def kernel(self, role_name: str):
        """The compiled kernel behind one of the role's names."""
        return getattr(import_module(self.module), self.kernels[role_name])


_REGISTRY: dict[str, dict[str, PlugIn]] = {role: {} for role in ROLES}


def register(plugin: PlugIn) -> PlugIn:
    """Make a plug-in available by (role, name); a name is registered once (the same
    plug-in again, as a module imported twice does, is no second registration)."""
    known = _REGISTRY[plugin.role]
    if plugin.name in known and known[plugin.name] != plugin:
        raise ValueError(f"{plugin.role} {plugin.name!r}: registered twice")
    known[plugin.name] = plugin
    return plugin


def unregister(role: str, name: str) -> None:
    """Forget a plug-in (a test's own, say); built-ins come back on the next read."""
    _REGISTRY[role].pop(name, None)


# the modules whose import registers the built-in plug-ins
_BUILTIN = ("pneumadrive.plant.friction", "pneumadrive.plant.flow", "pneumadrive.plant.lapped",
            "pneumadrive.plant.chamber", "pneumadrive.plant.thermal",
            "pneumadrive.control.laws", "pneumadrive.control.supervisors")


#: the entry-point group of plug-ins outside the package
ENTRY_POINTS = "pneumadrive.plugins"
_entry_points_loaded = False


def _load_builtins() -> None:
    global _entry_points_loaded
    for name in _BUILTIN:
        import_module(name)
    if not _entry_points_loaded:
        _entry_points_loaded = True
        _load_entry_points()


def _load_entry_points() -> None:
    """Import every module of the ``pneumadrive.plugins`` entry points: a broken one is a
    warning naming it, not a failure of every other run."""
    import warnings
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINTS):
        try:
            ep.load()
        except Exception as exc:  # a third party's module: say which, go on
            dist = getattr(ep, "dist", None)
            warnings.warn(f"pneumadrive: the plug-in entry point {ep.name!r} = {ep.value!r}"
                          f"{f' of {dist.name}' if dist is not None else ''} did not load: "
                          f"{type(exc).__name__}: {exc}", stacklevel=3)


def compile_error(used, exc: BaseException) -> ParameterError | None:
    """If ``exc`` came out of numba's compiler while compiling kernels of ``used`` (the
    plug-ins of one compiled loop) and one of them is from outside the package: a
    one-line error naming it and numba's reason (numba may raise even a bare KeyError
    for a record slot a kernel reads and its record lacks). Else None: ours to report."""
    import os
    import re

    outside = [p for p in used if not p.module.startswith("pneumadrive.")]
    if not outside:
        return None
    tb, in_numba = exc.__traceback__, False
    while tb is not None:
        if f"{os.sep}numba{os.sep}" in tb.tb_frame.f_code.co_filename:
            in_numba = True
            break
        tb = tb.tb_next
    if not in_numba:
        return None
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip()
    lines = [x.strip() for x in text.splitlines() if x.strip()]
    reason = next((x for x in lines if not x.startswith(("Failed in", "During:", "<source"))),
                  "") or type(exc).__name__
    if isinstance(exc, KeyError):
        reason = f"a record has no slot {exc.args[0]!r} (KeyError)"
    names = ", ".join(f"{p.role} plug-in {p.name!r} ({p.module})" for p in outside)
    return ParameterError(f"{names}: its kernels did not compile: {reason[:300]}")


def load_plugins(names, base=None) -> tuple[str, ...]:
    """Import the plug-in modules a scenario lists (``plugins = [...]``): a module name,
    or a ``.py`` file (relative to ``base``, the scenario file's folder). Returns the
    names as given; a module that fails to import is a one-line error naming it."""
    import importlib.util
    import sys
    from pathlib import Path

    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ParameterError(f"plugins = {names!r}: expected a list of module names or "
                             ".py files")
    for name in names:
        if not isinstance(name, str) or not name:
            raise ParameterError(f"plugins: {name!r}: expected a module name or a .py file")
        try:
            if name.endswith(".py"):
                path = Path(name)
                if not path.is_absolute() and base is not None:
                    path = Path(base) / path
                path = path.resolve()
                if not path.is_file():
                    raise ParameterError(f"plugins: {name!r}: no such file ({path})")
                module = f"pneumadrive_plugin_{path.stem}"
                if getattr(sys.modules.get(module), "__file__", None) != str(path):
                    spec = importlib.util.spec_from_file_location(module, path)
                    mod = importlib.util.module_from_spec(spec)
                    sys.modules[module] = mod
                    try:
                        spec.loader.exec_module(mod)
                    except BaseException:
                        sys.modules.pop(module, None)
                        raise
            else:
                import_module(name)
        except ParameterError:
            raise
        except Exception as exc:
            raise ParameterError(f"plugins: {name!r} did not import: "
                                 f"{type(exc).__name__}: {exc}") from None
    return tuple(names)


def get(role: str, name: str, *, field_name: str | None = None) -> PlugIn:
    """The plug-in ``name`` of ``role``; an unknown name gets a one-line error."""
    _load_builtins()
    known = _REGISTRY[role]
    if name not in known:
        where = field_name or role
        raise ParameterError(f"{where} = {name!r}: must be one of {tuple(sorted(known))}")
    return known[name]


def available(role: str) -> tuple[str, ...]:
    _load_builtins()
    return tuple(sorted(_REGISTRY[role]))
