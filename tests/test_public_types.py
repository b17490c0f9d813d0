"""Types on the public API, read from the source with ``ast``: every public function
(a name without a leading "_", and ``__init__``) annotates each of its parameters
and its return (``__init__`` needs no return), and no dataclass or NamedTuple field
is typed ``object``.

Nested functions and methods count too. ``COVERED`` lists the folders and modules
held to it. And every public function's, method's and record's annotations resolve
with typing.get_type_hints: each names a type its module imports at run time.
"""

import ast
import importlib
import inspect
import typing
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "wbimp_drake"
# Folders (every module under them, subfolders included) and single modules,
# relative to the package; EXCLUDED are modules inside a covered folder that are not.
COVERED = (".",)
EXCLUDED = ()


def covered_modules(package=PACKAGE, covered=COVERED, excluded=EXCLUDED):
    """The paths of the modules ``covered`` names, minus ``excluded``, sorted."""
    paths = set()
    for entry in covered:
        path = package / entry
        paths.update(path.rglob("*.py") if path.is_dir() else [path])
    return sorted(p for p in paths if p.relative_to(package).as_posix() not in excluded)


def _is_public(name):
    return not name.startswith("_") or name == "__init__"


def _parameters(function):
    arguments = function.args
    named = arguments.posonlyargs + arguments.args + arguments.kwonlyargs
    starred = [a for a in (arguments.vararg, arguments.kwarg) if a is not None]
    return [a for a in named + starred if a.arg not in ("self", "cls")]


def _names_object(annotation):
    """Whether ``object`` appears anywhere in an annotation (``object``, ``object |
    None``, ``dict[str, object]``, or the same as a string)."""
    if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):
        try:
            annotation = ast.parse(annotation.value, mode="eval").body
        except SyntaxError:
            return False
    return any(isinstance(node, ast.Name) and node.id == "object" for node in ast.walk(annotation))


def _is_record(node):
    """A class decorated as a dataclass, or one that derives from NamedTuple."""
    decorators = [d.func if isinstance(d, ast.Call) else d for d in node.decorator_list]
    dataclass = any(getattr(d, "attr", getattr(d, "id", None)) == "dataclass" for d in decorators)
    named_tuple = any(getattr(b, "attr", getattr(b, "id", None)) == "NamedTuple" for b in node.bases)
    return dataclass or named_tuple


def missing_types(path, root=PACKAGE):
    """["file:line: function: what is missing"] for the module at ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    where = path.relative_to(root.parent).as_posix()
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _is_public(node.name):
            bare = [a.arg for a in _parameters(node) if a.annotation is None]
            if bare:
                found.append((node.lineno, f"{where}:{node.lineno}: {node.name}: no type on "
                                           f"{', '.join(bare)}"))
            if node.returns is None and node.name != "__init__":
                found.append((node.lineno, f"{where}:{node.lineno}: {node.name}: no return type"))
        elif isinstance(node, ast.ClassDef) and _is_record(node):
            for field in node.body:
                if isinstance(field, ast.AnnAssign) and _names_object(field.annotation):
                    name = getattr(field.target, "id", "?")
                    found.append((field.lineno, f"{where}:{field.lineno}: {node.name}.{name}: "
                                                "typed object"))
    return [line for _, line in sorted(found, key=lambda item: item[0])]


def test_every_public_function_and_field_has_a_real_type():
    modules = covered_modules()
    assert len(modules) > 40
    found = [line for path in modules for line in missing_types(path)]
    assert found == [], f"{len(found)} missing types:\n" + "\n".join(found)


def _lazy_third_party_names(module):
    """The names a module imports under ``if TYPE_CHECKING:`` from outside the package
    (matplotlib's Axes, say, kept out of the import time of every command), imported
    here for real; the package's own types may not hide there."""
    tree = ast.parse(inspect.getsource(module))
    names = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for statement in node.body:
                if isinstance(statement, ast.ImportFrom) and statement.level == 0 and not (
                        statement.module or "").startswith(PACKAGE.name):
                    imported = importlib.import_module(statement.module)
                    names.update({alias.asname or alias.name: getattr(imported, alias.name)
                                  for alias in statement.names})
                elif isinstance(statement, ast.Import):
                    names.update({(alias.asname or alias.name).split(".")[0]:
                                  importlib.import_module(alias.name.split(".")[0])
                                  for alias in statement.names
                                  if not alias.name.startswith(PACKAGE.name)})
    return names


def unresolved_annotations(module_name):
    """["module.function: error"] for each public function, method and record of the
    module whose annotations typing.get_type_hints cannot resolve: a name the module
    does not import at run time."""
    module = importlib.import_module(module_name)
    lazy = _lazy_third_party_names(module)
    found = []
    for name, value in vars(module).items():
        if (not (inspect.isfunction(value) or inspect.isclass(value))
                or value.__module__ != module_name or not _is_public(name)):
            continue
        members = [(name, value)]
        if inspect.isclass(value):
            members += [(f"{name}.{attribute}", member) for attribute, member in vars(value).items()
                        if inspect.isfunction(member) and _is_public(attribute)]
        for label, member in members:
            try:
                typing.get_type_hints(member, localns=lazy)
            except Exception as error:  # the message names the missing type
                found.append(f"{module_name}.{label}: {type(error).__name__}: {error}")
    return found


def test_every_annotation_resolves_at_run_time():
    names = [".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
             for path in covered_modules()]
    names = [name.removesuffix(".__init__") for name in names if not name.endswith("__main__")]
    found = [line for name in names for line in unresolved_annotations(name)]
    assert found == [], f"{len(found)} unresolved annotations:\n" + "\n".join(found)

TOY = '''
import dataclasses
from typing import NamedTuple


def typed(x: int, *args: float, flag: bool = False, **kw: str) -> int:
    def inner(y):
        return y
    return x


def untyped(x, y: int):
    pass


def _private(x):
    pass


class Thing:
    def __init__(self, value):
        self.value = value

    def method(self) -> int:
        return 1

    @property
    def size(self):
        return 0


@dataclasses.dataclass
class Record:
    a: object
    b: int | None = None
    c: "dict[str, object]" = None


class Pair(NamedTuple):
    left: float
    right: object


class Plain:
    anything: object = None
'''


def test_the_check_names_each_missing_type(tmp_path):
    package = tmp_path / "pkg"
    (package / "toy").mkdir(parents=True)
    (package / "toy" / "mod.py").write_text(TOY)
    (package / "toy" / "other.py").write_text("def f(x: int) -> int:\n    return x\n")
    found = [line for path in covered_modules(package, ("toy",), ())
             for line in missing_types(path, package)]
    assert found == [
        "pkg/toy/mod.py:7: inner: no type on y",
        "pkg/toy/mod.py:7: inner: no return type",
        "pkg/toy/mod.py:12: untyped: no type on x",
        "pkg/toy/mod.py:12: untyped: no return type",
        "pkg/toy/mod.py:21: __init__: no type on value",
        "pkg/toy/mod.py:28: size: no return type",
        "pkg/toy/mod.py:34: Record.a: typed object",
        "pkg/toy/mod.py:36: Record.c: typed object",
        "pkg/toy/mod.py:41: Pair.right: typed object",
    ]
    # A scope of one typed module, and an excluded one, find nothing.
    assert covered_modules(package, ("toy/other.py",), ()) == [package / "toy" / "other.py"]
    assert missing_types(package / "toy" / "other.py", package) == []
    assert covered_modules(package, ("toy",), ("toy/mod.py",)) == [package / "toy" / "other.py"]


def test_the_resolution_check_names_a_type_imported_for_annotations_only(tmp_path, monkeypatch):
    (tmp_path / "hints_toy.py").write_text(
        "from __future__ import annotations\nfrom typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from decimal import Decimal\n    from fractions import Fraction\n"
        "from pathlib import Path\n\n\n"
        "def fine(path: Path) -> Decimal:\n    pass\n\n\n"
        "def hidden(x: Fraction) -> MissingType:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    # A third-party name under TYPE_CHECKING resolves (imported here); a name never
    # imported does not.
    assert unresolved_annotations("hints_toy") == [
        "hints_toy.hidden: NameError: name 'MissingType' is not defined"]
