"""The sandbox module xacro runs in: module xacro is data, not a program.

While the expander holds xacro (:func:`~.xacro_shortcuts.exclusive_xacro`), a module's
xacro

- reads files only inside its allowed folders (the module's own folder and the shared
  folders), by a real path (``..`` and symlinks resolved), at most :data:`MAX_FILE_BYTES`
  each: ``xacro:include`` (globs too), ``xacro.load_yaml``;
- sees no environment and no machine path: ``$(env)``, ``$(optenv)``, ``$(find)``,
  ``$(eval)``, ``$(cwd)`` and ``$(dirname)`` are refused; ``$(arg NAME)`` stays;
- evaluates ``${...}`` in a checked namespace: the expression's syntax tree is checked
  (no dunder or frame-introspection names, no ``str.format``, no ``:=``) and rewritten so
  that operators and calls that can make large values (``*``, ``**``, ``<<``, ``+``,
  ``%``, ``join``, ``ljust``...) are checked before they run, and every iteration and
  every value made is charged to a budget per expansion; ``vars`` and ``type`` are gone;
- makes at most :data:`MAX_ELEMENTS` elements and values of at most :data:`MAX_VALUE`
  characters or items.

Every refusal is a :class:`SandboxError` naming the file (and the line where it can be
found); the expander turns it into a :class:`~modrobot.errors.XacroError`.
"""

from __future__ import annotations

# os.path on text paths: xacro's own API, and faster on the hot path.
# ruff: noqa: PTH100, PTH114, PTH118, PTH120, PTH206, PTH207
import ast
import glob
import math
import os
import re
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import xacro
import yaml

from ..._files import read_bounded
from ...errors import InputFileError

MAX_FILE_BYTES = 1_000_000
"""Largest xacro or YAML file a module may read [bytes]."""
MAX_VALUE = 1_000_000
"""Largest value an expression may make: characters of a string, items of a container."""
MAX_INT_BITS = 1 << 16
"""Largest integer an expression may make [bits] (about 19,700 decimal digits)."""
MAX_WIDTH = 10_000
"""Largest field width or precision in ``%`` formatting and f-strings."""
BUDGET = 1_000_000
"""Work one expansion may do: iterations plus characters and items of values made."""
MAX_ELEMENTS = 200_000
"""Elements one expansion may evaluate or copy."""
MAX_SECONDS = 5.0
"""Longest time one expansion may take [s] (checked as work is charged, at every element
evaluated and at every node xacro moves into place)."""

_REFUSED_ATTRS = frozenset(
    [
        "format",
        "format_map",
        "mro",
        "gi_frame",
        "gi_code",
        "gi_yieldfrom",
        "gi_running",
        "gi_suspended",
        "cr_frame",
        "cr_code",
        "cr_await",
        "cr_origin",
        "ag_frame",
        "ag_code",
        "ag_await",
        "f_back",
        "f_globals",
        "f_locals",
        "f_builtins",
        "f_code",
        "f_trace",
        "f_lasti",
        "tb_frame",
        "tb_next",
        "tb_lasti",
        "co_code",
        "co_consts",
        "co_names",
    ]
)
"""Attributes that reach interpreter internals without a dunder name (frames, code,
format strings, which read attributes)."""

_SIZED = (str, bytes, list, tuple, dict, set, frozenset, range)


class SandboxError(Exception):
    """Module xacro did something a module may not do (not a ``XacroException``: an
    ``optional`` include cannot swallow it)."""


class _State:
    """The sandbox of the expansion in progress (xacro is held exclusively)."""

    def __init__(self) -> None:
        self.roots: tuple[Path, ...] = ()
        self.prefixes: tuple[str, ...] = ()
        """The roots as text, each ending with a separator."""
        self.active = False
        self.budget = BUDGET
        self.elements = MAX_ELEMENTS
        self.deadline = 0.0


STATE = _State()


def begin(roots: Sequence[Path]) -> None:
    """Start an expansion that may read files below ``roots`` (real paths)."""
    if roots != STATE.roots:
        STATE.roots = tuple(roots)
        STATE.prefixes = tuple(os.path.join(str(r), "") for r in roots)
    STATE.budget = BUDGET
    STATE.elements = MAX_ELEMENTS
    STATE.deadline = time.monotonic() + MAX_SECONDS


def _current_file() -> str:
    stack = getattr(xacro, "filestack", None) or [None]
    return str(stack[-1]) if stack[-1] else "<xacro>"


def refuse(problem: str, snippet: str | None = None) -> SandboxError:
    """A refusal naming the file being read (and the line holding ``snippet``)."""
    place = _current_file()
    if snippet:
        line = _line_of(place, snippet)
        if line is not None:
            place = f"{place}:{line}"
    return SandboxError(f"{place}: {problem}")


def _line_of(path: str, snippet: str) -> int | None:
    try:
        text = read_bounded(path, MAX_FILE_BYTES).decode("utf-8", "replace")
    except (InputFileError, OSError):
        return None
    at = text.find(snippet)
    return text.count("\n", 0, at) + 1 if at >= 0 else None


def spend(amount: int, what: str = "") -> None:
    """Charge ``amount`` to the expansion's budget."""
    STATE.budget -= amount
    if STATE.budget < 0:
        raise refuse(
            f"the expansion does too much work (more than {BUDGET:,} steps and items)"
            + (f": {what}" if what else "")
        )
    check_time()


def check_time() -> None:
    """Refuse the expansion once it has taken longer than :data:`MAX_SECONDS`."""
    if STATE.active and time.monotonic() > STATE.deadline:
        raise refuse(f"the expansion takes too long (more than {MAX_SECONDS:g} s)")


def replace_node(node: Any, by: Any, content_only: bool = False) -> None:
    """xacro's ``replace_node``: the same DOM calls in the same order, the deadline
    checked at each node moved. minidom finds each insertion point by a linear search
    of the parent's children, so a macro bomb's flat run of siblings costs quadratic
    time inside one call, with no element evaluated in between."""
    parent = node.parentNode
    if by is not None:
        for doc in by if isinstance(by, list) else [by]:
            if content_only:
                c = doc.firstChild
                while c:
                    following = c.nextSibling
                    check_time()
                    parent.insertBefore(c, node)
                    c = following
            else:
                check_time()
                parent.insertBefore(doc, node)
    parent.removeChild(node)


# ----------------------------------------------------------------------------- files
def allowed(path: str | Path, shown: str | None = None) -> Path:
    """The path of ``path``, which must lie inside the sandbox's folders (or be one of
    them), ``..`` and symbolic links resolved (when a sandbox is active). A refusal
    shows ``shown`` (the path as the module wrote it) instead of ``path``."""
    if not STATE.active:
        return Path(path)
    lexical = os.path.normpath(os.path.abspath(path))
    for root in STATE.prefixes:
        if lexical == root[:-1]:
            if not os.path.islink(lexical):
                return Path(lexical)
        elif lexical.startswith(root):
            # Below a root by name: no symbolic link on the way down means below it.
            part = root[:-1]
            for name in lexical[len(root) :].split(os.sep):
                part = os.path.join(part, name)
                if os.path.islink(part):
                    break
            else:
                return Path(lexical)
    real = os.path.realpath(lexical)
    for root in STATE.prefixes:
        if real.startswith(root) or real == root[:-1]:
            return Path(real)
    folders = ", ".join(str(r) for r in STATE.roots)
    raise refuse(
        f"module xacro may read files only in the module's folder and the shared folders "
        f"({folders}); refused {str(path) if shown is None else shown!r}, outside them"
    )


def read_file(path: str | Path) -> bytes:
    """The bytes of an allowed file, read bounded."""
    real = allowed(path)
    try:
        return read_bounded(real, MAX_FILE_BYTES, "module xacro or YAML file")
    except InputFileError as e:
        raise refuse(e.problem + f" ({path})") from None


def get_include_files(filename_spec: str, symbols: Any) -> Iterator[str]:
    """``xacro.get_include_files``, confined to the sandbox (globs too)."""
    written = xacro.eval_text(filename_spec, symbols)
    spec = xacro.abs_filename_spec(written)
    shown = None
    if re.search("[*[?]+", spec):
        # The pattern as written is shown, never a name globbing found (outside names
        # would leak); no ``..`` (a pattern could climb out before matching).
        shown = str(written)
        if ".." in re.split(r"[\\/]", shown):
            raise refuse(f"a glob pattern may not contain '..' ({shown!r})")
        allowed(os.path.dirname(spec.split("*")[0].split("?")[0].split("[")[0]) or ".", shown)
        names = sorted(glob.glob(spec))
        if not names:
            xacro.warning(xacro.include_no_matches_msg.format(shown))
    else:
        names = [spec]
    for name in names:
        allowed(name, shown)
        xacro.all_includes.append(name)
        yield name


class _UnitLoader(yaml.SafeLoader):
    """YAML with xacro's unit tags (``!degrees`` ...), without changing ``SafeLoader``."""


for _unit in xacro.ConstructUnits:
    _UnitLoader.add_constructor(_unit.value.tag, _unit.constructor)


def load_yaml(filename: str) -> Any:
    """``xacro.load_yaml``, confined to the sandbox, bounded."""
    filename = xacro.abs_filename_spec(filename)
    data = read_file(filename)
    xacro.filestack.append(filename)
    try:
        value = yaml.load(data, Loader=_UnitLoader)
        _check_size(value, "the YAML file's content")
        return xacro.YamlListWrapper.wrap(value)
    finally:
        xacro.filestack.pop()
        xacro.all_includes.append(filename)


# ----------------------------------------------------------------------------- $(...)
_EXTENSIONS = {
    "env": "module xacro may not read environment variables; pass values as parameters",
    "optenv": "module xacro may not read environment variables; pass values as parameters",
    "find": "module xacro cannot look up ROS packages (there are none); include files by "
    "a path relative to the module or $(arg modrobot_shared)/...",
    "eval": "use a ${...} expression instead",
    "cwd": "module xacro may not see the machine's folders",
    "dirname": "module xacro may not see the machine's folders; use relative paths",
}


def make_eval_extension(plain: Any) -> Any:
    def eval_extension(s: str) -> Any:
        inner = s[2:-1].split()
        command = inner[0] if inner else ""
        if command in _EXTENSIONS:
            raise refuse(f"{s} is refused: {_EXTENSIONS[command]}", f"$({command}")
        return plain(s)

    return eval_extension


# ----------------------------------------------------------------------------- ${...}
class _Check(ast.NodeTransformer):
    """Refuses what module expressions may not use; routes risky operations to checks."""

    def __init__(self, expr: str) -> None:
        self.expr = expr

    def fail(self, problem: str) -> SandboxError:
        return refuse(f"{problem} in expression '{self.expr}'", self.expr)

    def visit_Name(self, node: ast.Name) -> Any:
        if node.id.startswith("__"):
            raise self.fail(f"name {node.id!r} is not allowed")
        return node

    def visit_Attribute(self, node: ast.Attribute) -> Any:
        if node.attr.startswith("__") or node.attr in _REFUSED_ATTRS:
            raise self.fail(f"attribute {node.attr!r} is not allowed")
        return self.generic_visit(node)

    def visit_NamedExpr(self, node: ast.NamedExpr) -> Any:
        raise self.fail("':=' is not allowed")

    def visit_BinOp(self, node: ast.BinOp) -> Any:
        self.generic_visit(node)
        helper = _BINOPS.get(type(node.op))
        if helper is None:
            return node
        return _call(helper, [node.left, node.right], node)

    def visit_Call(self, node: ast.Call) -> Any:
        self.generic_visit(node)
        return ast.copy_location(
            ast.Call(ast.Name("_mr_call", ast.Load()), [node.func, *node.args], node.keywords),
            node,
        )

    def visit_comprehension(self, node: ast.comprehension) -> Any:
        self.generic_visit(node)
        node.iter = _call("_mr_iter", [node.iter], node.iter)
        return node

    def visit_Starred(self, node: ast.Starred) -> Any:
        self.generic_visit(node)
        node.value = _call("_mr_iter", [node.value], node.value)
        return node

    def visit_Compare(self, node: ast.Compare) -> Any:
        self.generic_visit(node)
        node.comparators = [
            _call("_mr_iter", [c], c) if isinstance(op, (ast.In, ast.NotIn)) else c
            for op, c in zip(node.ops, node.comparators, strict=True)
        ]
        return node

    def visit_FormattedValue(self, node: ast.FormattedValue) -> Any:
        spec = node.format_spec
        if spec is not None:
            if not all(isinstance(v, ast.Constant) for v in getattr(spec, "values", [])):
                raise self.fail("a computed format specification is not allowed")
            text = "".join(str(v.value) for v in spec.values)  # type: ignore[attr-defined]
            if any(int(n) > MAX_WIDTH for n in re.findall(r"\d+", text)):
                raise self.fail(f"a field width above {MAX_WIDTH} is not allowed")
        node.value = _call("_mr_text", [self.visit(node.value)], node.value)
        return node


def _call(name: str, args: list[Any], where: Any) -> Any:
    return ast.copy_location(ast.Call(ast.Name(name, ast.Load()), args, []), where)


_BINOPS = {
    ast.Mult: "_mr_mul",
    ast.Pow: "_mr_pow",
    ast.LShift: "_mr_lshift",
    ast.Add: "_mr_add",
    ast.Mod: "_mr_mod",
}

_CODE: dict[str, Any] = {}


def compile_expr(expr: str) -> Any:
    """The checked code of a ``${...}`` expression (cached)."""
    code = _CODE.get(expr)
    if code is None:
        try:
            tree = ast.parse(expr.strip(), "<expression>", "eval")
        except (SyntaxError, ValueError, RecursionError, MemoryError) as e:
            raise xacro.XacroException(f"invalid expression: {expr!r} ({e})") from None
        tree = ast.fix_missing_locations(_Check(expr).visit(tree))
        code = compile(tree, "<expression>", "eval")
        if len(_CODE) > 4096:
            _CODE.clear()
        _CODE[expr] = code
    return code


def safe_eval(expr: str, globals: Any, locals: Any = None) -> Any:
    """``xacro.safe_eval`` in the sandbox: checked code, checked helpers, checked result."""
    code = compile_expr(expr)
    globals.update(__builtins__=_HELPERS)  # xacro empties the builtins; these stay
    value = eval(code, globals, locals)
    kind = type(value)
    if kind is str:
        if len(value) > MAX_VALUE:
            _check_size(value, "the expression's value")
    elif kind is int:
        if value.bit_length() > MAX_INT_BITS:
            raise refuse(f"the expression's value is an integer of more than {MAX_INT_BITS} bits")
    elif kind not in _SCALARS:
        _check_size(value, "the expression's value")
    return value


_SCALARS = frozenset({float, int, bool, type(None)})


def _check_size(value: Any, what: str) -> None:
    """Refuse values larger than :data:`MAX_VALUE` (containers counted deeply, shared
    parts as often as they appear: that is what ``str()`` would write)."""
    left = [MAX_VALUE]

    def walk(v: Any, depth: int) -> None:
        if isinstance(v, (str, bytes)):
            left[0] -= len(v)
        elif isinstance(v, int):
            if v.bit_length() > MAX_INT_BITS:
                raise refuse(f"{what} is an integer of more than {MAX_INT_BITS} bits")
            left[0] -= 1
        elif isinstance(v, range):
            left[0] -= len(v)
        elif isinstance(v, (list, tuple, set, frozenset, dict)):
            left[0] -= len(v) + 1
            if left[0] >= 0 and depth < 50:
                for item in v.items() if isinstance(v, dict) else v:
                    walk(item, depth + 1)
                    if left[0] < 0:
                        break
        else:
            left[0] -= 1
        if left[0] < 0:
            raise refuse(f"{what} is larger than {MAX_VALUE:,} characters or items")

    walk(value, 0)


def _size(v: Any) -> int:
    return len(v) if isinstance(v, _SIZED) else 1


def _mr_mul(a: Any, b: Any) -> Any:
    ta, tb = type(a), type(b)
    if ta is float or tb is float:
        return a * b
    if ta is int and tb is int:
        if a.bit_length() + b.bit_length() > MAX_INT_BITS:
            raise refuse(f"a product larger than {MAX_INT_BITS} bits")
        return a * b
    for seq, n in ((a, b), (b, a)):
        if isinstance(n, int) and isinstance(seq, (str, bytes, list, tuple)):
            if n > 0:
                count = _deep(seq) * n
                if count > MAX_VALUE:
                    raise refuse(
                        f"a repetition of {count:,} characters or items (at most {MAX_VALUE:,})"
                    )
                spend(count)
            return a * b
    return a * b


def _deep(seq: Any) -> int:
    if isinstance(seq, (str, bytes)):
        return len(seq)
    left = [MAX_VALUE + 1]
    try:
        _check_deep(seq, left)
    except _TooBig:
        return MAX_VALUE + 1
    return MAX_VALUE + 1 - left[0]


class _TooBig(Exception):
    pass


def _check_deep(v: Any, left: list[int]) -> None:
    left[0] -= _size(v) if isinstance(v, _SIZED) else 1
    if left[0] < 0:
        raise _TooBig
    if isinstance(v, (list, tuple, set, frozenset, dict)):
        for item in v.values() if isinstance(v, dict) else v:
            if isinstance(item, (list, tuple, str, bytes, range, dict, set, frozenset)):
                _check_deep(item, left)


def _mr_pow(a: Any, b: Any) -> Any:
    if (
        type(a) is int
        and type(b) is int
        and b > 1
        and abs(a) > 1
        and a.bit_length() * b > MAX_INT_BITS
    ):
        raise refuse(f"a power larger than {MAX_INT_BITS} bits")
    return a**b


def _mr_lshift(a: Any, b: Any) -> Any:
    if isinstance(a, int) and isinstance(b, int) and a and a.bit_length() + b > MAX_INT_BITS:
        raise refuse(f"a shift larger than {MAX_INT_BITS} bits")
    return a << b


def _mr_add(a: Any, b: Any) -> Any:
    if type(a) is float or type(b) is float or type(a) is int:
        return a + b
    if isinstance(a, (str, bytes, list, tuple)) and isinstance(b, (str, bytes, list, tuple)):
        n = len(a) + len(b)
        if n > MAX_VALUE:
            raise refuse(f"a concatenation of {n:,} characters or items (at most {MAX_VALUE:,})")
        spend(n)
    return a + b


_WIDTH = re.compile(r"%[-#0 +]*(\*|\d+)?(?:\.(\*|\d+))?")


def _mr_mod(a: Any, b: Any) -> Any:
    if isinstance(a, (str, bytes)):
        text = a if isinstance(a, str) else a.decode("latin-1")
        args = b if isinstance(b, tuple) else (b,)
        for match in _WIDTH.finditer(text):
            for group in match.groups():
                if group == "*":
                    if any(isinstance(x, int) and abs(x) > MAX_WIDTH for x in args):
                        raise refuse(f"a field width above {MAX_WIDTH}")
                elif group and int(group) > MAX_WIDTH:
                    raise refuse(f"a field width above {MAX_WIDTH}")
        spend(len(text) + _text_size(b, "the values to format with '%'"))
    return a % b


def _text_size(value: Any, what: str) -> int:
    """About the length of ``str(value)``, refused above :data:`MAX_VALUE` (before the
    text is made)."""
    if isinstance(value, (str, bytes)):
        if len(value) > MAX_VALUE:
            raise refuse(f"{what} are larger than {MAX_VALUE:,} characters")
        return len(value)
    if type(value) in _SCALARS:
        return 1
    left = [MAX_VALUE + 1]
    try:
        _check_deep(value, left)
    except _TooBig:
        raise refuse(f"{what} are larger than {MAX_VALUE:,} characters or items") from None
    _check_size(value, what)
    return MAX_VALUE + 1 - left[0]


def _mr_text(value: Any) -> Any:
    """``value``, whose text (an f-string makes it) is not too large."""
    if type(value) not in _SCALARS:
        spend(_text_size(value, "the value to write in an f-string"))
    return value


def _mr_iter(it: Any) -> Any:
    """``it``, its items charged to the budget (lazily, for iterators)."""
    if isinstance(it, _SIZED):
        spend(len(it), "iterating")
        return it
    if isinstance(it, dict) or not hasattr(type(it), "__next__"):
        return it
    return _counted(it)


def _counted(it: Any) -> Iterator[Any]:
    state = STATE
    for item in it:
        state.budget -= 1
        if state.budget < 0:
            spend(0, "iterating")
        yield item


_WIDTH_METHODS = frozenset({"ljust", "rjust", "center", "zfill"})


def _mr_call(func: Any, *args: Any, **kwargs: Any) -> Any:
    """A call, its lazy arguments counted, its sized arguments charged, the methods and
    functions that make large values checked first, its result charged."""
    special = _SPECIAL.get(id(func))
    if special is not None:
        args = special(args, kwargs) or args
    elif getattr(func, "__self__", None) is not None and type(func).__name__ in _METHOD_TYPES:
        args = _check_method(func, args, kwargs)
        receiver = func.__self__
        if isinstance(receiver, (str, bytes, list, tuple)) and func.__name__ != "append":
            STATE.budget -= len(receiver)  # most methods scan their receiver
            if STATE.budget < 0:
                spend(0, f"calling {func.__name__}")
    if args and id(args[0]) in _CALLBACKS and id(func) in _TAKES_CALLBACK:
        args = (_CALLBACKS[id(args[0])], *args[1:])
    if "key" in kwargs and id(kwargs["key"]) in _CALLBACKS:
        kwargs["key"] = _CALLBACKS[id(kwargs["key"])]
    if args:
        args = tuple(
            _counted(a) if hasattr(type(a), "__next__") and not isinstance(a, _SIZED) else a
            for a in args
        )
        for a in args:
            if isinstance(a, _SIZED):
                STATE.budget -= len(a)
        if STATE.budget < 0:
            spend(0, f"calling {getattr(func, '__name__', 'a function')}")
    value = func(*args, **kwargs)
    if isinstance(value, _SIZED):
        spend(len(value))
    elif type(value) is int and value.bit_length() > MAX_INT_BITS:
        raise refuse(f"an integer of more than {MAX_INT_BITS} bits")
    else:
        check_time()
    return value


_METHOD_TYPES = frozenset({"builtin_function_or_method", "method-wrapper"})


def _check_method(func: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> tuple[Any, ...]:
    """Check a call of a built-in method before it runs; its arguments (``join``'s
    items listed, counted)."""
    name, obj = func.__name__, func.__self__
    if isinstance(obj, type) or type(obj).__name__ == "module":
        if name == "fromkeys" or not isinstance(obj, type):
            return args
        raise refuse(f"calling {obj.__name__}.{name} unbound is not allowed")
    if name in _WIDTH_METHODS or name == "to_bytes":
        width = args[0] if args else kwargs.get("width", kwargs.get("length", 0))
        if isinstance(width, int) and width > MAX_VALUE:
            raise refuse(f"{name}({width}) makes more than {MAX_VALUE:,} characters")
    elif name == "expandtabs" and isinstance(obj, str):
        size = args[0] if args else kwargs.get("tabsize", 8)
        if isinstance(size, int) and len(obj) + obj.count("\t") * size > MAX_VALUE:
            raise refuse(f"expandtabs makes more than {MAX_VALUE:,} characters")
    elif name == "replace" and isinstance(obj, (str, bytes)) and len(args) >= 2:
        old, new = args[0], args[1]
        count = obj.count(old) if old else len(obj) + 1
        if len(obj) + count * len(new) > MAX_VALUE:
            raise refuse(f"replace makes more than {MAX_VALUE:,} characters")
    elif name == "join" and isinstance(obj, (str, bytes)) and args:
        items = list(_mr_iter(args[0]))
        total = sum(len(x) if isinstance(x, (str, bytes)) else 0 for x in items)
        if total + len(obj) * len(items) > MAX_VALUE:
            raise refuse(f"join makes more than {MAX_VALUE:,} characters")
        return (items, *args[1:])
    elif (
        name in ("extend", "update")
        and isinstance(obj, (list, set, dict))
        and args
        and isinstance(args[0], _SIZED)
        and len(obj) + len(args[0]) > MAX_VALUE
    ):
        raise refuse(f"{name} makes more than {MAX_VALUE:,} items")
    return args


def _limit_factorial(args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    if any(isinstance(a, int) and a > 5000 for a in args):
        raise refuse("factorial, comb and perm take numbers up to 5000")


def _limit_round(args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    digits = args[1] if len(args) > 1 else kwargs.get("ndigits")
    if isinstance(digits, int) and abs(digits) > MAX_WIDTH:
        raise refuse(f"round takes up to {MAX_WIDTH} digits")


def _deep_arg(args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    for a in args:
        if not isinstance(a, (float, int, str)):
            _check_size(a, "the value to convert to text")


def _limit_prod(args: tuple[Any, ...], kwargs: dict[str, Any]) -> tuple[Any, ...]:
    """``math.prod``: numbers only, the product's bits estimated first."""
    if not args:
        return args
    items = list(_mr_iter(args[0]))
    _product_bits([*items, kwargs.get("start", 1)], "prod")
    return (items, *args[1:])


def _limit_lcm(args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    _product_bits(args, "lcm")


def _product_bits(items: Sequence[Any], name: str) -> None:
    bits = 0
    for x in items:
        if type(x) is int or type(x) is bool:
            bits += x.bit_length()
        elif type(x) is not float:
            raise refuse(f"{name} takes numbers")
    if bits > MAX_INT_BITS:
        raise refuse(f"{name} makes an integer larger than {MAX_INT_BITS} bits")


def _str_of(value: Any) -> str:
    _deep_arg((value,), {})
    return str(value)


def _repr_of(value: Any) -> str:
    _deep_arg((value,), {})
    return repr(value)


_CALLBACKS: dict[int, Any] = {id(str): _str_of, id(repr): _repr_of}
"""Checked stand-ins for ``str`` and ``repr`` given as callbacks (``map(str, ...)``)."""
_TAKES_CALLBACK = frozenset({id(map), id(filter)})


_SPECIAL: dict[int, Any] = {
    id(math.factorial): _limit_factorial,
    id(math.comb): _limit_factorial,
    id(math.perm): _limit_factorial,
    id(round): _limit_round,
    id(str): _deep_arg,
    id(repr): _deep_arg,
    id(math.prod): _limit_prod,
    id(math.lcm): _limit_lcm,
}

_HELPERS = {
    "_mr_mul": _mr_mul,
    "_mr_pow": _mr_pow,
    "_mr_lshift": _mr_lshift,
    "_mr_add": _mr_add,
    "_mr_mod": _mr_mod,
    "_mr_iter": _mr_iter,
    "_mr_call": _mr_call,
}


def _refused_function(name: str) -> Any:
    def refused(*args: Any, **kwargs: Any) -> Any:
        raise refuse(f"python.{name}() is not available to module xacro")

    return refused


def _bounded_message(plain: Any) -> Any:
    """xacro's ``message``/``warning``/``error``: arguments bounded, no file locations."""

    def bounded(*args: Any, **kwargs: Any) -> Any:
        _text_size(args, "the message's values")
        kwargs["print_location"] = False
        return plain(*args, **kwargs)

    return bounded


def _fatal(*args: Any) -> Any:
    _text_size(args, "the message's values")
    raise xacro.XacroException(" ".join(map(str, args)))


def _no_machine_path(name: str) -> Any:
    def refused(*args: Any, **kwargs: Any) -> Any:
        raise refuse(f"xacro.{name}() is refused: module xacro may not see the machine's folders")

    return refused


def global_symbols() -> dict[str, Any]:
    """xacro's global symbols, with the sandbox's ``load_yaml``, bounded messages, and
    without ``vars`` and ``type`` (which reach the interpreter's classes) nor
    ``abs_filename`` and ``print_location`` (which show the machine's folders)."""
    symbols = dict(xacro._global_symbols)
    ns = xacro.NameSpace()
    ns.update(symbols["xacro"])
    ns["load_yaml"] = load_yaml
    for name in ("message", "warning", "error"):
        ns[name] = _bounded_message(ns[name])
    ns["fatal"] = _fatal
    for name in ("abs_filename", "print_location"):
        ns[name] = _no_machine_path(name)
    symbols["xacro"] = ns
    symbols["load_yaml"] = load_yaml
    symbols["abs_filename"] = ns["abs_filename"]
    python = xacro.NameSpace()
    python.update(symbols["python"])
    for name in ("vars", "type"):
        python[name] = _refused_function(name)
    symbols["python"] = python
    return symbols


GLOBAL_SYMBOLS = global_symbols()
