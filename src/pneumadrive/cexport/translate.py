"""The controller's numba kernels translated to C99, statement by statement.

The kernels a built-in controller runs (the step template's ``control_step``, the law's
and the supervisor's plug-in kernels, the pressure law, the control model's terms and
Levant's differentiator) are written in a small subset of Python: numbers, records
(``M.mass``, ``H.mode = ...``), fixed-size arrays of a record (``M.phi``), ``if``,
``for i in range(c.shape[0])``, tuples returned and unpacked, ``min``, ``max``,
``abs``, ``math.sqrt``, ``math.exp``, ``**`` and calls of other kernels. This module
reads each kernel's source (``ast``) and writes the same operations in the same order,
every expression parenthesised as Python groups it, so that a C compiler that keeps
IEEE semantics (no fast-math, no contraction of a * b + c into one rounding) computes
the same doubles as numba, which keeps them too. Anything outside the subset is refused
by name (:class:`TranslationError`), never guessed.

Types: every number is a C ``double`` except a record's integer slots (``int64_t``)
and loop indices; a record is a pointer to its struct (generated from the record's
dtype, :func:`struct_text`); a tuple-returning kernel returns through pointers.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from dataclasses import dataclass, field

import numpy as np


class TranslationError(Exception):
    """A kernel uses Python the C translation does not cover."""


@dataclass(frozen=True)
class RecType:
    """A record argument: its C struct name and numpy dtype."""

    struct: str
    dtype: np.dtype

    def slot(self, name: str):
        if name not in self.dtype.names:
            raise TranslationError(f"record {self.struct} has no slot {name!r}")
        sub = self.dtype[name]
        if sub.shape:
            return ArrType(int(sub.shape[0]))
        return "int" if sub.kind in "iub" else "double"


@dataclass(frozen=True)
class ArrType:
    """A record's fixed-size float array slot, passed on as a pointer."""

    size: int


def c_double(value: float) -> str:
    """A double literal that reads back as ``value`` exactly."""
    value = float(value)
    if math.isinf(value):
        return "HUGE_VAL" if value > 0 else "(-HUGE_VAL)"
    if math.isnan(value):
        raise TranslationError("a NaN constant")
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    return f"({text})" if text.startswith("-") else text


def struct_text(rec: RecType) -> str:
    """The C struct of a record's dtype (its slots in order)."""
    lines = [f"typedef struct {rec.struct} {{"]
    for name in rec.dtype.names:
        sub = rec.dtype[name]
        if sub.shape:
            lines.append(f"    double {name}[{int(sub.shape[0])}];")
        elif sub.kind in "iub":
            lines.append(f"    int64_t {name};")
        else:
            lines.append(f"    double {name};")
    lines.append(f"}} {rec.struct};")
    return "\n".join(lines)


def struct_value(rec: RecType, value: np.void) -> str:
    """A C initialiser of a packed record's values."""
    parts = []
    for name in rec.dtype.names:
        v = value[name]
        if rec.dtype[name].shape:
            parts.append(f".{name} = {{{', '.join(c_double(x) for x in np.ravel(v))}}}")
        elif rec.dtype[name].kind in "iub":
            parts.append(f".{name} = {int(v)}")
        else:
            parts.append(f".{name} = {c_double(v)}")
    return "{" + ", ".join(parts) + "}" if parts else "{0}"


_BUILTINS = {"min", "max", "abs", "float", "int", "range"}


def _py_func(obj):
    return getattr(obj, "py_func", obj)


@dataclass
class _Function:
    name: str
    params: list
    types: tuple
    returns: object           # "double", "void" or ("tuple", n)
    text: str = ""


@dataclass
class Translator:
    """Translates kernels on demand; :attr:`functions` holds them in an order a C file
    can define them (callees first)."""

    prefix: str = "pd_"
    functions: dict = field(default_factory=dict)
    order: list = field(default_factory=list)

    # --- functions -------------------------------------------------------------------------
    def function(self, fn, types: tuple, glob: dict | None = None) -> _Function:
        """The C function of kernel ``fn`` for argument ``types``."""
        fn = _py_func(fn)
        key = (fn, types)
        if key in self.functions:
            return self.functions[key]
        source = textwrap.dedent(inspect.getsource(fn))
        tree = ast.parse(source).body[0]
        if not isinstance(tree, ast.FunctionDef):
            raise TranslationError(f"{fn.__name__}: not a function definition")
        params = [a.arg for a in tree.args.args]
        if len(params) != len(types):
            raise TranslationError(f"{fn.__name__}: called with {len(types)} arguments, "
                                   f"takes {len(params)}")
        same = [k for k in self.functions if k[0] is fn]
        name = f"{self.prefix}{fn.__name__.lstrip('_')}" + (f"_{len(same)}" if same else "")
        out = _Function(name, params, types, _returns(tree))
        self.functions[key] = out          # before the body: recursion is refused below
        body = _Body(self, fn, dict(zip(params, types)), out,
                     glob if glob is not None else fn.__globals__)
        out.text = body.translate(tree)
        self.order.append(out)
        return out

    def signature(self, f: _Function) -> str:
        args = []
        for p, t in zip(f.params, f.types):
            if isinstance(t, RecType):
                args.append(f"{t.struct} *{p}")
            elif isinstance(t, ArrType):
                args.append(f"const double *{p}")
            else:
                args.append(f"double {p}")
        if isinstance(f.returns, tuple):
            args += [f"double *_r{i}" for i in range(f.returns[1])]
        ret = "double" if f.returns == "double" else "void"
        return f"static {ret} {f.name}({', '.join(args) or 'void'})"


def _returns(tree: ast.FunctionDef):
    """'double', 'void' or ('tuple', n), from the function's return statements."""
    kinds = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Return):
            if node.value is None:
                kinds.add("void")
            elif isinstance(node.value, ast.Tuple):
                kinds.add(("tuple", len(node.value.elts)))
            else:
                kinds.add("value")
    if not kinds:
        return "void"
    tuples = {k for k in kinds if isinstance(k, tuple)}
    if tuples:
        if len(tuples) > 1 or kinds - tuples - {"value"}:
            raise TranslationError(f"{tree.name}: returns tuples of several lengths")
        return tuples.pop()         # a 'value' is then a call returning that tuple
    if kinds == {"void"}:
        return "void"
    if "void" in kinds:
        raise TranslationError(f"{tree.name}: returns a value on some paths only")
    return "double"


class _Body:
    def __init__(self, tr: Translator, fn, types: dict, out: _Function, glob: dict):
        self.tr, self.fn, self.types, self.out, self.glob = tr, fn, dict(types), out, glob
        self.locals: dict[str, str] = {}
        self.lines: list[str] = []
        self.tmp = 0

    def fail(self, node, what: str):
        raise TranslationError(f"{self.fn.__name__}, line {getattr(node, 'lineno', '?')}: "
                               f"{what} has no C translation here")

    # --- the body ----------------------------------------------------------------------
    def translate(self, tree: ast.FunctionDef) -> str:
        for stmt in tree.body:
            self.stmt(stmt, 1)
        decls = [f"    {'int64_t' if t == 'int' else 'double'} {n};"
                 for n, t in self.locals.items()]
        decls += [f"    (void){p};" for p in self.out.params]   # some are unused
        return (self.tr.signature(self.out) + "\n{\n" + "\n".join(decls + self.lines)
                + "\n}\n")

    def emit(self, depth: int, text: str):
        self.lines.append("    " * depth + text)

    def local(self, name: str, kind: str = "double"):
        if name in self.types:
            if not isinstance(self.types[name], str):
                self.fail(None, f"assigning the record argument {name!r}")
            return                      # a number argument: a C parameter, by value
        self.locals.setdefault(name, kind)

    def stmt(self, s, d):
        if isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant) and isinstance(s.value.value, str):
                return  # a docstring
            if isinstance(s.value, ast.Call):
                self.emit(d, self.call(s.value, want="void") + ";")
                return
            self.fail(s, "an expression statement")
        if isinstance(s, ast.Pass):
            return
        if isinstance(s, ast.Assign):
            if len(s.targets) != 1:
                self.fail(s, "a chained assignment")
            self.assign(s.targets[0], s.value, d)
            return
        if isinstance(s, ast.AugAssign):
            op = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}.get(type(s.op))
            if op is None:
                self.fail(s, "this augmented assignment")
            target = self.target(s.target)
            left = f"(double){target}" if op == "/" else target
            self.emit(d, f"{target} = {left} {op} {self.expr(s.value)};")
            return
        if isinstance(s, ast.If):
            self.emit(d, f"if ({self.expr(s.test)}) {{")
            for x in s.body:
                self.stmt(x, d + 1)
            if s.orelse:
                self.emit(d, "} else {")
                for x in s.orelse:
                    self.stmt(x, d + 1)
            self.emit(d, "}")
            return
        if isinstance(s, ast.For):
            self.loop(s, d)
            return
        if isinstance(s, ast.Return):
            self.ret(s, d)
            return
        self.fail(s, f"a {type(s).__name__} statement")

    def loop(self, s: ast.For, d):
        it = s.iter
        if not (isinstance(s.target, ast.Name) and isinstance(it, ast.Call)
                and isinstance(it.func, ast.Name) and it.func.id == "range"
                and len(it.args) == 1 and not s.orelse):
            self.fail(s, "a loop other than for i in range(n)")
        n = it.args[0]
        if (isinstance(n, ast.Subscript) and isinstance(n.value, ast.Attribute)
                and n.value.attr == "shape" and isinstance(n.value.value, ast.Name)
                and isinstance(self.types.get(n.value.value.id), ArrType)):
            bound = str(self.types[n.value.value.id].size)
        else:
            bound = f"(int64_t)({self.expr(n)})"
        i = s.target.id
        self.local(i, "int")
        self.emit(d, f"for ({i} = 0; {i} < {bound}; {i}++) {{")
        for x in s.body:
            self.stmt(x, d + 1)
        self.emit(d, "}")

    def ret(self, s: ast.Return, d):
        kind = self.out.returns
        if s.value is None:
            self.emit(d, "return;")
        elif isinstance(kind, tuple):
            if isinstance(s.value, ast.Tuple):
                values = [self.expr(e) for e in s.value.elts]
                temps = []
                for v in values:           # all evaluated before any is stored
                    t = self.fresh()
                    self.emit(d, f"double {t} = {v};")
                    temps.append(t)
                for i, t in enumerate(temps):
                    self.emit(d, f"*_r{i} = {t};")
            elif isinstance(s.value, ast.Call):
                self.emit(d, self.call(s.value, want=kind,
                                       outs=[f"_r{i}" for i in range(kind[1])]) + ";")
            else:
                self.fail(s, "returning this")
            self.emit(d, "return;")
        else:
            self.emit(d, f"return {self.expr(s.value)};")

    def fresh(self) -> str:
        self.tmp += 1
        return f"_t{self.tmp}"

    def assign(self, target, value, d):
        if isinstance(target, ast.Tuple):
            names = target.elts
            if isinstance(value, ast.Tuple):
                if len(value.elts) != len(names):
                    self.fail(target, "unpacking of another length")
                temps = []
                for e in value.elts:
                    t = self.fresh()
                    self.emit(d, f"double {t} = {self.expr(e)};")
                    temps.append(t)
                for n, t in zip(names, temps):
                    self.emit(d, f"{self.target(n)} = {t};")
                return
            if isinstance(value, ast.Call):
                temps = [self.fresh() for _ in names]
                for t in temps:
                    self.emit(d, f"double {t};")
                self.emit(d, self.call(value, want=("tuple", len(names)),
                                       outs=[f"&{t}" for t in temps], pointers=False) + ";")
                for n, t in zip(names, temps):
                    self.emit(d, f"{self.target(n)} = {t};")
                return
            self.fail(target, "unpacking this")
        self.emit(d, f"{self.target(target)} = {self.expr(value)};")

    def target(self, t) -> str:
        if isinstance(t, ast.Name):
            self.local(t.id)
            return t.id
        if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name):
            rec = self.types.get(t.value.id)
            if isinstance(rec, RecType):
                if isinstance(rec.slot(t.attr), ArrType):
                    self.fail(t, "assigning a record's array")
                return f"{t.value.id}->{t.attr}"
        self.fail(t, "this assignment target")

    # --- expressions -------------------------------------------------------------------
    def expr(self, e) -> str:
        if isinstance(e, ast.Constant):
            if isinstance(e.value, bool):
                return "1" if e.value else "0"
            if isinstance(e.value, int):
                return c_double(e.value)
            if isinstance(e.value, float):
                return c_double(e.value)
            self.fail(e, f"the constant {e.value!r}")
        if isinstance(e, ast.Name):
            if e.id in self.types:
                if not isinstance(self.types[e.id], str):
                    self.fail(e, f"the record {e.id!r} as a number")
                return e.id
            if e.id in self.locals:
                return e.id
            value = self.glob.get(e.id)
            if isinstance(value, bool):
                return "1" if value else "0"
            if isinstance(value, (int, float, np.integer, np.floating)):
                return c_double(float(value))
            self.fail(e, f"the name {e.id!r}")
        if isinstance(e, ast.Attribute):
            if isinstance(e.value, ast.Name):
                rec = self.types.get(e.value.id)
                if isinstance(rec, RecType):
                    rec.slot(e.attr)
                    return f"{e.value.id}->{e.attr}"
                module = self.glob.get(e.value.id)
                if module is math and e.attr in ("pi", "e", "inf"):
                    return c_double(getattr(math, e.attr))
            self.fail(e, "this attribute")
        if isinstance(e, ast.BinOp):
            a, b = self.expr(e.left), self.expr(e.right)
            if isinstance(e.op, ast.Pow):
                return f"pow({a}, {b})"
            op = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}.get(type(e.op))
            if op is None:
                self.fail(e, f"the operator {type(e.op).__name__}")
            if op == "/":   # Python's true division, also of two integer slots
                return f"((double){a} / {b})"
            return f"({a} {op} {b})"
        if isinstance(e, ast.UnaryOp):
            if isinstance(e.op, ast.USub):
                return f"(-{self.expr(e.operand)})"
            if isinstance(e.op, ast.UAdd):
                return self.expr(e.operand)
            if isinstance(e.op, ast.Not):
                return f"(!{self.expr(e.operand)})"
        if isinstance(e, ast.BoolOp):
            op = " && " if isinstance(e.op, ast.And) else " || "
            return "(" + op.join(self.expr(v) for v in e.values) + ")"
        if isinstance(e, ast.Compare):
            ops = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">",
                   ast.GtE: ">="}
            parts, left = [], e.left
            for op, right in zip(e.ops, e.comparators):
                if type(op) not in ops:
                    self.fail(e, f"the comparison {type(op).__name__}")
                parts.append(f"({self.expr(left)} {ops[type(op)]} {self.expr(right)})")
                left = right
            return parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"
        if isinstance(e, ast.IfExp):
            return f"({self.expr(e.test)} ? {self.expr(e.body)} : {self.expr(e.orelse)})"
        if isinstance(e, ast.Subscript):
            if isinstance(e.value, ast.Name) and isinstance(self.types.get(e.value.id), ArrType):
                return f"{e.value.id}[(int64_t)({self.expr(e.slice)})]"
            self.fail(e, "this subscript")
        if isinstance(e, ast.Call):
            return self.call(e, want="double")
        self.fail(e, f"a {type(e).__name__} expression")

    def array(self, a):
        """(ArrType, C pointer expression) of a record's array slot, or of a conditional
        choosing between two of one size; else None."""
        if (isinstance(a, ast.Attribute) and isinstance(a.value, ast.Name)
                and isinstance(self.types.get(a.value.id), RecType)
                and isinstance(self.types[a.value.id].slot(a.attr), ArrType)):
            return self.types[a.value.id].slot(a.attr), f"{a.value.id}->{a.attr}"
        if isinstance(a, ast.IfExp):
            one, two = self.array(a.body), self.array(a.orelse)
            if one is not None and two is not None and one[0] == two[0]:
                return one[0], f"({self.expr(a.test)} ? {one[1]} : {two[1]})"
        return None

    def call(self, e: ast.Call, *, want, outs=(), pointers=True) -> str:
        if e.keywords:
            self.fail(e, "keyword arguments")
        f = e.func
        if isinstance(f, ast.Name) and f.id in _BUILTINS and f.id not in self.glob:
            args = [self.expr(a) for a in e.args]
            if f.id in ("min", "max"):
                if len(args) < 2:
                    self.fail(e, f"{f.id} of one argument")
                text = args[0]
                for a in args[1:]:       # Python's: the first of equal ones
                    text = f"{self.tr.prefix}{f.id}({text}, {a})"
                return text
            if f.id == "abs" and len(args) == 1:
                return f"fabs({args[0]})"
            if f.id == "float" and len(args) == 1:
                return f"((double)({args[0]}))"
            self.fail(e, f"{f.id}()")
        if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                and self.glob.get(f.value.id) is math):
            if f.attr in ("sqrt", "exp", "log", "sin", "cos", "tanh", "fabs") and len(e.args) == 1:
                return f"{f.attr}({self.expr(e.args[0])})"
            self.fail(e, f"math.{f.attr}")
        if not isinstance(f, ast.Name) or f.id not in self.glob:
            self.fail(e, "this call")
        target = self.glob[f.id]
        if not hasattr(_py_func(target), "__code__"):
            self.fail(e, f"calling {f.id!r}")
        types, args = [], []
        for a in e.args:
            if isinstance(a, ast.Name) and isinstance(self.types.get(a.id), RecType):
                types.append(self.types[a.id])
                args.append(a.id)
            elif (array := self.array(a)) is not None:
                types.append(array[0])
                args.append(array[1])
            else:
                types.append("double")
                args.append(self.expr(a))
        fn = _py_func(target)
        sig = inspect.signature(fn)
        params = list(sig.parameters.values())
        for p in params[len(args):]:          # defaults, written in
            if p.default is inspect.Parameter.empty:
                self.fail(e, f"{f.id}() without its argument {p.name!r}")
            types.append("double")
            args.append(c_double(p.default))
        callee = self.tr.function(target, tuple(types))
        if isinstance(callee.returns, tuple):
            if want != callee.returns:
                self.fail(e, f"{f.id}() (returns {callee.returns[1]} values) here")
            args += list(outs)
        elif want == "double" and callee.returns != "double":
            self.fail(e, f"{f.id}() (returns nothing) as a value")
        return f"{callee.name}({', '.join(args)})"


__all__ = ["ArrType", "RecType", "TranslationError", "Translator", "c_double", "struct_text",
           "struct_value"]
