"""The layering of the package, checked against the picture of ``docs/architecture.md``.

The architecture page's table ``## Layers`` is the only place the layers are written down: each row is a layer
(its number first) and the backticked names of its second cell are its *units*, a top-level module
``mrcontrol/NAME.py`` or a subpackage ``mrcontrol/NAME/``. The tests below read that table and the package's
sources (with :mod:`ast`, nothing is imported) and check that

- every unit of the package is in the table exactly once, and every unit of the table exists;
- no import points up a layer (a module imports only modules of its own layer or of lower layers);
- the run-time imports between modules have no cycle;
- every module declares ``__all__``, naming only what it defines or imports.

The checker is the functions of this file, which take a package folder and a layers mapping (unit -> layer
number); the tests ``test_checker_*`` run them on small packages written in ``tmp_path`` so that each check is
seen to fail when it should.
"""

from __future__ import annotations

import ast
import re
import textwrap
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import NamedTuple

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "mrcontrol"
ARCHITECTURE = REPO / "docs" / "architecture.md"

#: files of a package folder that are no unit of a layer: the lazy re-exports (through importlib strings) and the
#: ``python -m`` entry point
NOT_UNITS = ("__init__", "__main__")


# --- the layers of the architecture page ------------------------------------------------------------------------


def parse_layers(markdown: str, section: str = "Layers") -> list[tuple[int, str]]:
    """The ``(layer number, unit)`` pairs of the table of section ``## {section}`` of ``markdown``, in order.

    A row counts when its first cell starts with a number (the layer); the backticked names of its second cell
    are the units. Only the section's own lines are read (up to the next heading of level 1 or 2), so that other
    tables of the page are not taken for layers. A unit listed twice appears twice (see :func:`unit_problems`).
    """
    lines = markdown.splitlines()
    heading = re.compile(rf"^##\s+{re.escape(section)}\s*$")
    start = next((i for i, line in enumerate(lines) if heading.match(line.strip())), None)
    if start is None:
        raise ValueError(f"no section '## {section}' in the architecture page")
    pairs: list[tuple[int, str]] = []
    for line in lines[start + 1:]:
        stripped = line.strip()
        if re.match(r"^#{1,2}\s", stripped):
            break
        if not stripped.startswith("|"):
            continue
        cells = [cell.strip() for cell in stripped.strip("|").split("|")]
        number = re.match(r"^(\d+)", cells[0])
        if number is None or len(cells) < 2:
            continue
        pairs.extend((int(number.group(1)), unit) for unit in re.findall(r"`([^`]+)`", cells[1]))
    return pairs


def layer_map(pairs: Iterable[tuple[int, str]]) -> dict[str, int]:
    """The layers mapping ``unit -> layer number`` of the pairs of :func:`parse_layers`."""
    return {unit: layer for layer, unit in pairs}


def read_layers(path: Path = ARCHITECTURE) -> list[tuple[int, str]]:
    """The ``(layer, unit)`` pairs of the architecture page at ``path``."""
    return parse_layers(path.read_text(encoding="utf-8"))


# --- the modules of a package -----------------------------------------------------------------------------------


def package_files(root: Path) -> list[Path]:
    """Every ``.py`` file of the package folder ``root``, sorted (hidden folders and ``__pycache__`` left out)."""
    return sorted(
        path for path in root.rglob("*.py")
        if not any(part.startswith(".") or part == "__pycache__" for part in path.relative_to(root).parts)
    )


def module_name(root: Path, path: Path) -> str:
    """The dotted name of the module of file ``path`` (a package's ``__init__.py`` is the package)."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def package_modules(root: Path) -> dict[str, Path]:
    """``module name -> file`` of every module of the package folder ``root``."""
    return {module_name(root, path): path for path in package_files(root)}


def package_units(root: Path) -> set[str]:
    """The units of the package: its top-level modules and its subpackages (not ``__init__``, ``__main__``)."""
    units = set()
    for path in package_files(root):
        parts = path.relative_to(root).parts
        unit = parts[0] if len(parts) > 1 else path.stem
        if unit not in NOT_UNITS:
            units.add(unit)
    return units


def unit_of(root: Path, module: str) -> str | None:
    """The unit of ``module`` (``pkg.x`` and ``pkg.x.y`` are unit ``x``), None for the package itself."""
    parts = module.split(".")
    if parts[0] != root.name or len(parts) < 2 or parts[1] in NOT_UNITS:
        return None
    return parts[1]


def unit_problems(root: Path, pairs: Iterable[tuple[int, str]]) -> list[str]:
    """What is wrong in the table's units: a unit listed twice, a unit of the package not listed, a listed
    unit the package does not have."""
    pairs = list(pairs)
    existing = package_units(root)
    problems = []
    seen: dict[str, int] = {}
    for layer, unit in pairs:
        if unit in seen:
            problems.append(f"{unit} is listed twice (layers {seen[unit]} and {layer})")
        seen.setdefault(unit, layer)
    for unit in sorted(existing - seen.keys()):
        kind = "subpackage" if (root / unit).is_dir() else "module"
        problems.append(f"{root.name}/{unit}{'/' if kind == 'subpackage' else '.py'} ({kind}) is in no layer")
    for unit in sorted(seen.keys() - existing):
        problems.append(f"{unit} (layer {seen[unit]}) is listed but {root.name}/{unit}.py and "
                        f"{root.name}/{unit}/ do not exist")
    return problems


# --- the imports of a package -----------------------------------------------------------------------------------


class Import(NamedTuple):
    """One import of a module of the package by a module of the package."""

    path: str  #: the importing file, relative to the package's parent folder
    line: int
    source: str  #: the importing module
    target: str  #: the imported module
    type_only: bool  #: inside an ``if TYPE_CHECKING:`` block
    exists: bool  #: the imported module is a file of the package


def is_type_checking(test: ast.expr) -> bool:
    """Whether an ``if`` test is ``TYPE_CHECKING`` or ``typing.TYPE_CHECKING``."""
    if isinstance(test, ast.Name):
        return test.id == "TYPE_CHECKING"
    return (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
            and isinstance(test.value, ast.Name) and test.value.id == "typing")


def _walk(nodes: Iterable[ast.AST], type_only: bool = False) -> Iterator[tuple[ast.Import | ast.ImportFrom, bool]]:
    """Every import statement below ``nodes`` (functions, classes, ``try`` blocks included), with whether it is
    inside an ``if TYPE_CHECKING:`` block."""
    for node in nodes:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node, type_only
        elif isinstance(node, ast.If) and is_type_checking(node.test):
            yield from _walk(node.body, True)
            yield from _walk(node.orelse, type_only)
        else:
            yield from _walk(ast.iter_child_nodes(node), type_only)


def _existing(name: str, modules: Mapping[str, Path]) -> tuple[str, bool]:
    """``name`` and whether it is a module of the package."""
    return name, name in modules


def resolve(node: ast.Import | ast.ImportFrom, source: str, is_package: bool, package: str,
            modules: Mapping[str, Path]) -> list[tuple[str, bool]]:
    """The modules of ``package`` that an import statement of module ``source`` imports, each with whether it
    exists.

    Relative imports are resolved against the module's package (a package's ``__init__`` is its own package);
    ``from PKG import NAME`` is the submodule ``PKG.NAME`` when that is a file, else ``PKG`` itself.
    """
    def in_package(name: str) -> bool:
        return name == package or name.startswith(package + ".")

    if isinstance(node, ast.Import):
        return [_existing(alias.name, modules) for alias in node.names if in_package(alias.name)]
    if node.level:
        parts = source.split(".") if is_package else source.split(".")[:-1]
        if node.level - 1 >= len(parts):
            return []  # beyond the top-level package: not an import of the package
        base = ".".join(parts[:len(parts) - (node.level - 1)])
        origin = f"{base}.{node.module}" if node.module else base
    else:
        if node.module is None or not in_package(node.module):
            return []
        origin = node.module
    targets = []
    for alias in node.names:
        submodule = f"{origin}.{alias.name}"
        targets.append((submodule, True) if submodule in modules else _existing(origin, modules))
    return list(dict.fromkeys(targets))


def collect_imports(root: Path) -> list[Import]:
    """Every import of a module of the package folder ``root`` by one of its files, in file and line order."""
    modules = package_modules(root)
    imports = []
    for path in package_files(root):
        source = module_name(root, path)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        shown = path.relative_to(root.parent).as_posix()
        for node, type_only in _walk(tree.body):
            for target, exists in resolve(node, source, path.name == "__init__.py", root.name, modules):
                imports.append(Import(shown, node.lineno, source, target, type_only, exists))
    return sorted(imports, key=lambda i: (i.path, i.line, i.target))


# --- the checks -------------------------------------------------------------------------------------------------


def missing_imports(root: Path) -> list[str]:
    """The imports of modules of the package that are no file of it (``file:line imports module``): an import
    inside a function or a TYPE_CHECKING block is not run by importing the package, so nothing else finds them."""
    return [f"{i.path}:{i.line} imports {i.target}, which is no module of {root.name}/"
            for i in collect_imports(root) if not i.exists]


def layer_violations(root: Path, layers: Mapping[str, int]) -> list[str]:
    """Every import up a layer (``file:line imports module (layer X -> layer Y)``), type-only imports included.

    An import from a module of unit A to a module of unit B is allowed when B's layer is A's or lower. Modules
    of no listed unit (the package's ``__init__``, ``__main__``, units missing from the table) are left to
    :func:`unit_problems`.
    """
    violations = []
    for i in collect_imports(root):
        source_unit, target_unit = unit_of(root, i.source), unit_of(root, i.target)
        if source_unit not in layers or target_unit not in layers:
            continue
        if layers[target_unit] > layers[source_unit]:
            note = ", type-only" if i.type_only else ""
            violations.append(f"{i.path}:{i.line} imports {i.target} "
                              f"(layer {layers[source_unit]} -> layer {layers[target_unit]}{note})")
    return violations


def import_graph(root: Path) -> dict[str, dict[str, Import]]:
    """The graph of run-time imports: ``module -> {imported module: its first import}``, every module a node
    (a package's ``__init__`` its own), type-only imports and imports of missing modules left out."""
    graph: dict[str, dict[str, Import]] = {module: {} for module in package_modules(root)}
    for i in collect_imports(root):
        if i.exists and not i.type_only:
            graph[i.source].setdefault(i.target, i)
    return graph


def strongly_connected(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` (Tarjan), each sorted, in the order Tarjan closes them."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in graph.get(node, ()):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def import_cycles(root: Path) -> list[list[Import]]:
    """One cycle of run-time imports per strongly connected component that has one, as its imports in order
    (the shortest cycle through the component's first module, by name)."""
    graph = import_graph(root)
    cycles = []
    for component in strongly_connected(graph):
        start, members = component[0], set(component)
        if len(component) == 1 and start not in graph[start]:
            continue
        # breadth-first from start back to start, inside the component
        previous: dict[str, Import] = {}
        queue = deque([start])
        while queue:
            node = queue.popleft()
            if start in graph[node]:
                path = [graph[node][start]]
                while node != start:
                    path.append(previous[node])
                    node = previous[node].source
                cycles.append(path[::-1])
                break
            for succ, edge in sorted(graph[node].items()):
                if succ in members and succ not in previous and succ != start:
                    previous[succ] = edge
                    queue.append(succ)
    return cycles


def format_cycle(cycle: list[Import]) -> str:
    """``a -> b -> ... -> a`` and, below it, the ``file:line`` of each import."""
    head = " -> ".join([cycle[0].source] + [edge.target for edge in cycle])
    return "\n".join([head] + [f"    {edge.source} -> {edge.target}: {edge.path}:{edge.line}" for edge in cycle])


def _strings(nodes: Iterable[ast.expr | None]) -> list[str] | None:
    """The values of ``nodes`` if every one is a string constant, else None."""
    nodes = list(nodes)
    strings = [node.value for node in nodes if isinstance(node, ast.Constant) and isinstance(node.value, str)]
    return strings if len(strings) == len(nodes) else None


def _names_of(value: ast.expr, dicts: Mapping[str, ast.Dict]) -> list[str] | None:
    """The names of an ``__all__`` value: a list or tuple of strings, or ``sorted``/``list``/``tuple`` of a
    module-level dict literal with string keys (a lazy re-export's table); None for anything else."""
    if isinstance(value, ast.List | ast.Tuple):
        return _strings(value.elts)
    if (isinstance(value, ast.Call) and isinstance(value.func, ast.Name)
            and value.func.id in ("sorted", "list", "tuple") and len(value.args) == 1 and not value.keywords
            and isinstance(value.args[0], ast.Name) and value.args[0].id in dicts):
        return _strings(dicts[value.args[0].id].keys)
    return None


def _bound_names(target: ast.AST) -> Iterator[str]:
    for node in ast.walk(target):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            yield node.id


def defined_names(tree: ast.Module) -> tuple[set[str], bool]:
    """The names a module binds at run time (definitions, assignments, imports, also inside top-level ``if``,
    ``try``, ``with`` and loops, not inside ``if TYPE_CHECKING:``; ``global`` names of functions), and whether
    it has a ``from ... import *`` (whose names cannot be known)."""
    names: set[str] = set()
    star = False

    def visit(statements: Iterable[ast.stmt]) -> None:
        nonlocal star
        for node in statements:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names.add(node.name)
                continue
            if isinstance(node, ast.If) and is_type_checking(node.test):
                visit(node.orelse)
                continue
            if isinstance(node, ast.Import):
                names.update(alias.asname or alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                star = star or any(alias.name == "*" for alias in node.names)
                names.update(alias.asname or alias.name for alias in node.names if alias.name != "*")
            elif isinstance(node, ast.Assign):
                for target in node.targets:
                    names.update(_bound_names(target))
            elif isinstance(node, ast.AnnAssign | ast.AugAssign) and getattr(node, "value", None) is not None:
                names.update(_bound_names(node.target))
            elif isinstance(node, ast.For | ast.AsyncFor):
                names.update(_bound_names(node.target))
            elif isinstance(node, ast.With | ast.AsyncWith):
                for item in node.items:
                    if item.optional_vars is not None:
                        names.update(_bound_names(item.optional_vars))
            elif isinstance(node, ast.Try | ast.TryStar):
                names.update(handler.name for handler in node.handlers if handler.name)
            names.update(n.target.id for n in ast.walk(node) if isinstance(n, ast.NamedExpr))
            for field in ("body", "orelse", "finalbody", "handlers", "cases"):
                children = getattr(node, field, [])
                for child in children:
                    visit(child.body if isinstance(child, ast.ExceptHandler | ast.match_case) else [child])

    visit(tree.body)
    names.update(name for node in ast.walk(tree) if isinstance(node, ast.Global) for name in node.names)
    return names, star


def all_problems(root: Path) -> list[str]:
    """The files of the package without a valid ``__all__``: none at the top level, one that is not a list or
    tuple of strings, or one naming something the module neither defines nor imports.

    A package's ``__init__`` may name its submodules; a module with a module-level ``__getattr__`` (a lazy
    re-export) provides the names it lists, and may compute ``__all__`` from its table (see :func:`_names_of`).
    """
    problems = []
    for path in package_files(root):
        shown = path.relative_to(root.parent).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        dicts = {t.id: node.value for node in tree.body if isinstance(node, ast.Assign | ast.AnnAssign)
                 and isinstance(node.value, ast.Dict)
                 for t in (node.targets if isinstance(node, ast.Assign) else [node.target]) if isinstance(t, ast.Name)}
        values = [node.value for node in tree.body
                  if isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign) and node.value is not None
                  and any(isinstance(t, ast.Name) and t.id == "__all__"
                          for t in (node.targets if isinstance(node, ast.Assign) else [node.target]))]
        if not values:
            problems.append(f"{shown}: no top-level __all__")
            continue
        listed: list[str] = []
        for value in values:
            names = _names_of(value, dicts)
            if names is None:
                problems.append(f"{shown}:{value.lineno}: __all__ is not a list or tuple of strings")
                break
            listed.extend(names)
        else:
            defined, star = defined_names(tree)
            if star or "__getattr__" in defined:
                continue
            if path.name == "__init__.py":
                defined |= {p.stem if p.suffix else p.name for p in path.parent.iterdir()
                            if p.suffix == ".py" or (p / "__init__.py").exists()}
            undefined = [name for name in dict.fromkeys(listed) if name not in defined]
            if undefined:
                problems.append(f"{shown}: __all__ names what the module does not define: {', '.join(undefined)}")
    return problems


# --- the checks of the package ----------------------------------------------------------------------------------


def test_layer_table_lists_every_unit_once():
    """Every top-level module and subpackage of ``mrcontrol/`` is in exactly one layer of the table of
    docs/architecture.md, and every unit the table lists exists: the page is the source of the layers, so a unit
    it forgets (or one that no longer exists) would leave the layer rule unchecked for it."""
    problems = unit_problems(PACKAGE, read_layers())
    assert not problems, "the table ## Layers of docs/architecture.md and mrcontrol/ differ:\n" + "\n".join(problems)


def test_no_import_points_up_a_layer():
    """No module imports a module of a higher layer than its own, type-only imports (``if TYPE_CHECKING:``)
    included: the layers of docs/architecture.md say what may use what, and a type-only import up a layer still
    couples the lower layer to the higher one. Imports of modules that do not exist are reported too (one
    inside a function or a TYPE_CHECKING block fails only when it is run, or never)."""
    violations = missing_imports(PACKAGE) + layer_violations(PACKAGE, layer_map(read_layers()))
    assert not violations, f"{len(violations)} imports up a layer (docs/architecture.md):\n" + "\n".join(violations)


def test_no_import_cycle():
    """The run-time imports between the modules of ``mrcontrol`` (each file a node, a package's ``__init__``
    its own; imports inside functions and ``try`` blocks included, TYPE_CHECKING ones not) have no cycle: a
    cycle means neither module can be understood, tested or moved without the other, and the import order
    decides whether it works."""
    cycles = import_cycles(PACKAGE)
    assert not cycles, f"{len(cycles)} import cycle(s):\n" + "\n".join(format_cycle(c) for c in cycles)


def test_every_module_declares_all():
    """Every ``.py`` file of ``mrcontrol`` (``__init__.py`` files included) declares a top-level ``__all__``,
    a list or tuple of strings naming only what the module defines or imports: what a module offers the
    layers above it is then written down in the module."""
    problems = all_problems(PACKAGE)
    assert not problems, f"{len(problems)} files without a valid __all__:\n" + "\n".join(problems)


def readme_paths(markdown: str, section: str = "How it is built") -> list[str]:
    """The paths of the first column of the README's layout table: each backticked name, a later name of
    a cell relative to the folder of the cell's first (``mrcontrol/compiled.py``, ``execution.py``)."""
    text = markdown.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    paths = []
    for line in text.splitlines():
        cells = line.split("|")
        if len(cells) < 3 or not cells[1].strip().startswith("`"):
            continue
        names = cells[1].split("`")[1::2]
        folder = names[0].rstrip("/").rsplit("/", 1)[0] + "/" if "/" in names[0].rstrip("/") else ""
        paths += [names[0]] + [folder + name for name in names[1:]]
    return paths


def controller_name_comparisons(root: Path, kinds: Iterable[str], allowed: Iterable[str] = ()) -> list[str]:
    """Every comparison (``==``, ``!=``, ``in``) of a controller's ``name`` with anything, or of an attribute
    ``name`` with a literal kind name (or a tuple, list or set of them), in the files of ``root`` other than
    ``allowed`` (paths relative to ``root``'s parent): the places that tell kinds apart by name."""
    kinds, skip, found = set(kinds), set(allowed), []

    def literal(node: ast.expr) -> bool:
        if isinstance(node, ast.Constant):
            return node.value in kinds
        return isinstance(node, (ast.Tuple, ast.List, ast.Set)) and any(literal(item) for item in node.elts)

    for path in package_files(root):
        shown = path.relative_to(root.parent).as_posix()
        if shown in skip:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Compare):
                continue
            operands = [node.left, *node.comparators]
            names = [o for o in operands if isinstance(o, ast.Attribute) and o.attr == "name"]
            of_controller = any(isinstance(o.value, ast.Attribute) and o.value.attr == "controller" for o in names)
            if of_controller or (names and any(literal(o) for o in operands)):
                found.append(f"{shown}:{node.lineno}: {ast.unparse(node)}")
    return found


def test_readme_layout_table_matches_the_folders():
    """The README's layout table (## How it is built) names only paths that exist, and every top-level module
    and subpackage of ``mrcontrol/`` is in it: the table is where a newcomer looks for a module."""
    paths = readme_paths((REPO / "README.md").read_text(encoding="utf-8"))
    missing = [path for path in paths if not (REPO / path).exists()]
    named = {path.removeprefix("mrcontrol/").rstrip("/").removesuffix(".py") for path in paths
             if path.startswith("mrcontrol/")}
    absent = sorted(unit for unit in package_units(PACKAGE) if unit not in named)
    assert not missing and not absent, f"README.md's table names {missing} (not there) and misses {absent}"


def test_no_module_compares_a_controller_name():
    """No module tells the kinds of design apart by a controller's name: how a design runs is its runner's,
    chosen where the kinds are registered (mrcontrol/study/kinds.py, the one file allowed)."""
    from mrcontrol.study.kinds import KINDS

    found = controller_name_comparisons(PACKAGE, KINDS, allowed=("mrcontrol/study/kinds.py",))
    assert not found, "controller names compared outside the registry:\n" + "\n".join(found)


def test_checker_finds_controller_name_comparisons(tmp_path):
    """The name check finds ``design.controller.name == ...``, ``x.name in ("clairvoyant", ...)`` and spares
    other comparisons and the allowed file."""
    root = make_package(tmp_path, {
        "__init__.py": "",
        "a.py": "def f(d, x):\n    return d.controller.name == x\n",
        "b.py": "def g(c):\n    return c.name in ('clairvoyant', 'other')\n",
        "c.py": "def h(d):\n    return d.actuation == 'passive' and d.name == 'fine'\n",
        "kinds.py": "def k(d):\n    return d.controller.name == 'clairvoyant'\n",
    })
    found = controller_name_comparisons(root, {"clairvoyant", "passive"}, allowed=("pkg/kinds.py",))
    assert [line.split(":")[0] for line in found] == ["pkg/a.py", "pkg/b.py"]


def test_checker_reads_the_readme_table():
    """A cell's later names are taken relative to the folder of its first."""
    markdown = ("## How it is built\n\n| where | what |\n|---|---|\n| `models/` | m |\n"
                "| `mrcontrol/compiled.py`, `execution.py` | c |\n| `mrcontrol/study/` | s |\n\n## Next\n| `x` | y |\n")
    assert readme_paths(markdown) == ["models/", "mrcontrol/compiled.py", "mrcontrol/execution.py", "mrcontrol/study/"]


# --- the checker on small packages ------------------------------------------------------------------------------


def make_package(tmp_path: Path, files: Mapping[str, str], name: str = "pkg") -> Path:
    """A package folder ``tmp_path/name`` holding ``files`` (path inside the package -> source, dedented);
    every folder gets an empty ``__init__.py`` unless given one."""
    root = tmp_path / name
    for relative, source in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(source).lstrip("\n"), encoding="utf-8")
    for folder in [root, *(p for p in root.rglob("*") if p.is_dir())]:
        (folder / "__init__.py").touch()
    return root


def test_checker_reads_only_the_layers_table():
    """:func:`parse_layers` reads the rows of the ``## Layers`` table whose first cell starts with a number,
    the backticked names of the second cell being the units, and no other table of the page; the page's own
    table gives every unit one layer."""
    page = textwrap.dedent("""
        # Title

        | 1 not a layer | `elsewhere` | a table before the section |
        |---|---|---|

        ## Layers

        | layer | modules | what they are |
        |---|---|---|
        | 1 base | `a`, `b` | the `c` of a description is no unit |
        | 2 top | `d` | |

        ## Other

        | 3 not a layer | `e` | |
        """)
    assert parse_layers(page) == [(1, "a"), (1, "b"), (2, "d")]
    with pytest.raises(ValueError, match="Layers"):
        parse_layers("# no layers here\n")
    pairs = read_layers()
    assert layer_map(pairs)["errors"] == 1 and layer_map(pairs)["cli"] == 9
    assert len(pairs) == len(layer_map(pairs)), "a unit is listed twice in docs/architecture.md"


def test_checker_unit_problems(tmp_path):
    """:func:`unit_problems` reports a unit in no layer, a unit listed twice and a listed unit that does not
    exist, and leaves ``__init__`` and ``__main__`` out of the units."""
    root = make_package(tmp_path, {"a.py": "", "sub/x.py": "", "__main__.py": "", "free.py": ""})
    assert package_units(root) == {"a", "sub", "free"}
    assert unit_problems(root, [(1, "a"), (2, "sub"), (2, "free")]) == []
    problems = unit_problems(root, [(1, "a"), (2, "a"), (3, "gone"), (3, "sub")])
    assert problems == [
        "a is listed twice (layers 1 and 2)",
        "pkg/free.py (module) is in no layer",
        "gone (layer 3) is listed but pkg/gone.py and pkg/gone/ do not exist",
    ]


def test_checker_finds_a_cycle_through_a_function_level_import(tmp_path):
    """A cycle closed by an import inside a function (or a method, or a ``try`` block) is a cycle: the import
    runs when the function does, and the two modules still need each other."""
    root = make_package(tmp_path, {
        "a.py": """
            from . import b
            """,
        "b.py": """
            class K:
                def method(self):
                    try:
                        from .c import f
                    except ImportError:
                        raise
                    return f
            """,
        "c.py": """
            def f():
                from pkg.a import b
                return b
            """,
    })
    cycles = import_cycles(root)
    assert [format_cycle(c) for c in cycles] == ["\n".join([
        "pkg.a -> pkg.b -> pkg.c -> pkg.a",
        "    pkg.a -> pkg.b: pkg/a.py:1",
        "    pkg.b -> pkg.c: pkg/b.py:4",
        "    pkg.c -> pkg.a: pkg/c.py:2",
    ])]


def test_checker_type_checking_back_import_is_no_cycle_but_counts_for_layers(tmp_path):
    """An import inside ``if TYPE_CHECKING:`` (or ``if typing.TYPE_CHECKING:``) is not run, so it closes no
    cycle; it still couples the importing module to the imported one, so it counts for the layer rule. The
    ``else`` branch of such an ``if`` is run."""
    root = make_package(tmp_path, {
        "low.py": """
            import typing
            from typing import TYPE_CHECKING

            if TYPE_CHECKING:
                from .high import H
            if typing.TYPE_CHECKING:
                import pkg.high
            """,
        "high.py": """
            from .low import L
            """,
    })
    assert import_cycles(root) == []
    assert layer_violations(root, {"low": 1, "high": 2}) == [
        "pkg/low.py:5 imports pkg.high (layer 1 -> layer 2, type-only)",
        "pkg/low.py:7 imports pkg.high (layer 1 -> layer 2, type-only)",
    ]
    (root / "low.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    pass\n"
                                 "else:\n    from . import high\n", encoding="utf-8")
    assert [format_cycle(c).splitlines()[0] for c in import_cycles(root)] == ["pkg.high -> pkg.low -> pkg.high"]


def test_checker_reports_every_upward_import(tmp_path):
    """Every import up a layer is reported with its file and line, absolute or relative, at the top of a
    module, in a function or in a ``try`` block; imports down a layer or within one are allowed."""
    root = make_package(tmp_path, {
        "base.py": """
            import pkg.top
            from pkg.mid import thing

            try:
                from .top.deep import Deep
            except ImportError:
                pass


            def late():
                from .mid import other
                return other
            """,
        "mid.py": """
            from . import base
            from .top import deep
            """,
        "top/deep.py": """
            from ..mid import thing
            from .. import base
            from . import deep
            """,
    })
    assert layer_violations(root, {"base": 1, "mid": 2, "top": 3}) == [
        "pkg/base.py:1 imports pkg.top (layer 1 -> layer 3)",
        "pkg/base.py:2 imports pkg.mid (layer 1 -> layer 2)",
        "pkg/base.py:5 imports pkg.top.deep (layer 1 -> layer 3)",
        "pkg/base.py:11 imports pkg.mid (layer 1 -> layer 2)",
        "pkg/mid.py:2 imports pkg.top.deep (layer 2 -> layer 3)",
    ]
    assert layer_violations(root, {"base": 3, "mid": 2, "top": 1}) == [
        "pkg/mid.py:1 imports pkg.base (layer 2 -> layer 3)",
        "pkg/top/deep.py:1 imports pkg.mid (layer 1 -> layer 2)",
        "pkg/top/deep.py:2 imports pkg.base (layer 1 -> layer 3)",
    ]


def test_checker_resolves_from_dot_import_sibling_to_the_sibling(tmp_path):
    """``from . import sibling`` is an import of the submodule ``sibling``, not of the package's ``__init__``,
    so a submodule importing a sibling that way closes no cycle with the ``__init__`` that imports it; a name
    the ``__init__`` defines (``from . import NAME``) is an import of the ``__init__``, and that is a cycle.
    ``from ..x import Y`` and ``from .x import Y`` resolve against the file's package; a missing module is
    reported."""
    root = make_package(tmp_path, {
        "sub/__init__.py": """
            from .one import A
            """,
        "sub/one.py": """
            from . import two
            from ..other import Other
            A = two
            """,
        "sub/two.py": "",
        "other.py": """
            from .sub import one
            from .sub.two import X
            from .gone import G
            """,
    })
    targets = {(i.path, i.target) for i in collect_imports(root)}
    assert targets == {
        ("pkg/sub/__init__.py", "pkg.sub.one"),
        ("pkg/sub/one.py", "pkg.sub.two"),
        ("pkg/sub/one.py", "pkg.other"),
        ("pkg/other.py", "pkg.sub.one"),
        ("pkg/other.py", "pkg.sub.two"),
        ("pkg/other.py", "pkg.gone"),
    }
    assert missing_imports(root) == ["pkg/other.py:3 imports pkg.gone, which is no module of pkg/"]
    assert [format_cycle(c).splitlines()[0] for c in import_cycles(root)] == ["pkg.other -> pkg.sub.one -> pkg.other"]
    (root / "other.py").write_text("", encoding="utf-8")
    assert import_cycles(root) == []
    (root / "sub" / "two.py").write_text("from . import A\n", encoding="utf-8")
    assert [format_cycle(c).splitlines()[0] for c in import_cycles(root)] == [
        "pkg.sub -> pkg.sub.one -> pkg.sub.two -> pkg.sub"]


def test_checker_all_problems(tmp_path):
    """:func:`all_problems` lists the files with no top-level ``__all__``, with one that is not a list or
    tuple of strings, or with one naming what the module neither defines nor imports; it accepts submodules
    in a package's ``__all__`` and a lazy re-export (``__getattr__``) computing ``__all__`` from its table."""
    root = make_package(tmp_path, {
        "__init__.py": """
            _PUBLIC = {"Thing": ("good", "Thing")}
            __all__ = sorted(_PUBLIC)


            def __getattr__(name):
                raise AttributeError(name)
            """,
        "good.py": """
            import os.path
            from typing import TYPE_CHECKING

            try:
                from json import loads as parse
            except ImportError:
                parse = None
            if TYPE_CHECKING:
                pass
            X, (Y, Z) = 1, (2, 3)
            LIMIT: int = 3


            class Thing:
                pass


            def make():
                global MADE
                MADE = 1

            __all__ = ["os", "parse", "X", "Y", "Z", "LIMIT", "Thing", "make"]
            __all__ += ["MADE"]
            """,
        "none.py": """
            def f():
                __all__ = ["f"]
            """,
        "computed.py": """
            __all__ = [name for name in ("a",)]
            """,
        "undefined.py": """
            from typing import TYPE_CHECKING

            if TYPE_CHECKING:
                from .good import Thing
            __all__ = ("Thing", "ghost")
            """,
        "sub/__init__.py": """
            __all__ = ["leaf"]
            """,
        "sub/leaf.py": """
            __all__ = []
            """,
    })
    assert all_problems(root) == [
        "pkg/computed.py:1: __all__ is not a list or tuple of strings",
        "pkg/none.py: no top-level __all__",
        "pkg/undefined.py: __all__ names what the module does not define: Thing, ghost",
    ]
