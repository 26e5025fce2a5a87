"""The package's layers (README, "Layout"): imports go downward only, the core does no I/O.

Every check here reads the source (AST), so a new module is covered without listing it.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "torus_bench"

# Rank of each top-level part of the package: a module may import its own rank or lower.
# studies and report share a rank, but report renders study results, so studies must not
# import report (checked separately).
RANK = {"errors": 0, "resources": 0, "tomlfile": 0, "interrupts": 0, "progress": 0, "provenance": 0, "jit": 0,
        "model": 1,
        "paths": 2, "planning": 3, "sim": 4, "studies": 5, "report": 5, "cli": 6, "__init__": 7,
        "__main__": 7}


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def _part(file: Path) -> str:
    rel = file.relative_to(PKG)
    return rel.parts[0].removesuffix(".py")


def _imports(file: Path) -> list[tuple[int, str]]:
    """(line, module) of every torus_bench import in the file, also inside functions."""
    out = []
    for node in ast.walk(ast.parse(file.read_text(), str(file))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "torus_bench":
                out += [(node.lineno, f"torus_bench.{a.name}") for a in node.names]
            elif node.module.startswith("torus_bench."):
                out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("torus_bench.")]
    return out


def _calls(file: Path, name: str) -> list[int]:
    return [n.lineno for n in ast.walk(ast.parse(file.read_text()))
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == name]


def test_every_module_has_a_known_layer() -> None:
    unknown = {_part(f) for f in _modules()} - set(RANK)
    assert not unknown, f"modules outside the layers of RANK: {unknown}"


def test_imports_go_downward_only() -> None:
    bad = []
    for f in _modules():
        here = _part(f)
        for line, mod in _imports(f):
            there = mod.split(".")[1]
            if RANK[there] > RANK[here] or (here == "studies" and there == "report"):
                bad.append(f"{f.relative_to(PKG)}:{line} ({here}) imports {mod} ({there})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_only_the_cli_prints() -> None:
    bad = [f"{f.relative_to(PKG)}:{line}" for f in _modules() if _part(f) != "cli"
           for line in _calls(f, "print")]
    bad += [f"{f.relative_to(PKG)}: writes to sys.stdout/stderr" for f in _modules()
            if _part(f) != "cli" and ("sys.stdout" in f.read_text() or "sys.stderr" in f.read_text())]
    assert not bad, "print outside torus_bench/cli: " + ", ".join(bad)


def _writes(file: Path) -> list[int]:
    """Lines that open a file for writing or write one (open(..., 'w'), write_text, savefig,
    mkdir, os.replace, rec.save, np.savez)."""
    lines = []
    for n in ast.walk(ast.parse(file.read_text())):
        if not isinstance(n, ast.Call):
            continue
        f = n.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if name in {"write_text", "write_bytes", "savefig", "mkdir", "makedirs", "savez",
                    "savez_compressed", "to_parquet", "write_table", "mkstemp", "save"}:
            lines.append(n.lineno)
        # os.replace / os.rename (not dataclasses.replace or str.replace)
        if (name in {"replace", "rename"} and isinstance(f, ast.Attribute)
                and isinstance(f.value, ast.Name) and f.value.id == "os"):
            lines.append(n.lineno)
        if name == "open":
            modes = [a.value for a in n.args[1:2] if isinstance(a, ast.Constant)]
            modes += [k.value.value for k in n.keywords
                      if k.arg == "mode" and isinstance(k.value, ast.Constant)]
            if any(isinstance(m, str) and set(m) & set("wax+") for m in modes):
                lines.append(n.lineno)
    return lines


def test_only_report_writes_files() -> None:
    bad = [f"{f.relative_to(PKG)}:{line}" for f in _modules() if _part(f) != "report"
           for line in _writes(f)]
    assert not bad, "file writing outside torus_bench/report: " + ", ".join(bad)


def test_the_write_check_can_fail(tmp_path: Path) -> None:
    src = tmp_path / "x.py"
    src.write_text("import os\nfrom pathlib import Path\nopen('a', 'w')\nPath('b').write_text('c')\n"
                   "open('d')\n'e'.replace('e', 'f')\nos.replace('g', 'h')\n")
    assert _writes(src) == [3, 4, 7]


def test_no_import_cycles_between_modules() -> None:
    graph: dict[str, set[str]] = {}
    for f in _modules():
        name = "torus_bench." + ".".join(f.relative_to(PKG).with_suffix("").parts)
        name = name.removesuffix(".__init__")
        graph[name] = {m for _, m in _imports(f)}
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node: str, stack: list[str]) -> bool:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt not in graph:
                continue
            if state.get(nxt) == 1:
                cycle.extend(stack[stack.index(nxt):] + [node, nxt] if nxt in stack else [node, nxt])
                return True
            if state.get(nxt) is None and visit(nxt, stack + [node]):
                return True
        state[node] = 2
        return False

    for node in sorted(graph):
        # a package's __init__ re-exporting its own modules is not a cycle of concern
        if state.get(node) is None and visit(node, []):
            break
    assert not cycle, "import cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("heavy", ["matplotlib", "rerun", "torus_bench.cli", "torus_bench.report",
                                   "torus_bench.studies"])
def test_planning_imports_no_plotting_recording_or_cli(heavy: str) -> None:
    code = f"import sys, torus_bench.planning; print({heavy!r} in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", f"importing torus_bench.planning imports {heavy}"


# The planning internals a study or the CLI must not reach into: they call planning's public
# functions (torus_bench.planning.__all__: plan, check, the blocking bounds, static capacity).
DOOR_USERS = ("studies", "cli")
PLANNING_INTERNALS = ("torus_bench.planning.planners", "torus_bench.planning.kernels",
                      "torus_bench.planning.lp", "torus_bench.planning.projection_kernels")


def _internal_imports(file: Path) -> list[tuple[int, str]]:
    """Imports of planning internals in `file`, including `from torus_bench.planning import
    kernels` (a module named as a name)."""
    out = []
    for line, module in _imports(file):
        if module.startswith(PLANNING_INTERNALS):
            out.append((line, module))
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module == "torus_bench.planning":
            out += [(node.lineno, f"torus_bench.planning.{a.name}") for a in node.names
                    if f"torus_bench.planning.{a.name}".startswith(PLANNING_INTERNALS)]
    return out


def test_studies_and_cli_use_the_planning_door_only() -> None:
    bad = [f"{f.relative_to(PKG)}:{line} imports {module}"
           for f in _modules() if _part(f) in DOOR_USERS
           for line, module in _internal_imports(f)]
    assert not bad, "\n".join(bad)


def test_the_door_check_can_fail(tmp_path: Path) -> None:
    study = tmp_path / "study.py"
    study.write_text("from torus_bench.planning import kernels\n"
                     "from torus_bench.planning.planners.ra import ReachabilityPlanner\n"
                     "from torus_bench.planning.lp import LPSolver\n")
    assert [m for _, m in _internal_imports(study)] == [
        "torus_bench.planning.planners.ra", "torus_bench.planning.lp",
        "torus_bench.planning.kernels"]
    # what cli/ did before it went through the door, and the door itself
    command = tmp_path / "command.py"
    command.write_text("from torus_bench.planning.lp import LPSolver\n"
                       "from torus_bench.planning.planners.base import planner_names\n"
                       "from torus_bench.planning import LPSolver, planner_names, plan\n")
    assert [line for line, _ in _internal_imports(command)] == [1, 2]


# The import rule of torus_bench/__init__.py: only these may be imported inside a function
# without a reason; any other function-level import carries a `# here: <why>` comment above it.
LAZY_ALLOWED = {"matplotlib", "rerun", "toppra", "copp_py", "dask", "distributed", "pyarrow",
                "mujoco", "pinocchio", "proxsuite"}


def _unexplained_local_imports(file: Path) -> list[int]:
    src = file.read_text()
    lines = src.splitlines()
    tree = ast.parse(src, str(file))
    module_level = {id(n) for top in tree.body if not isinstance(top, ast.FunctionDef | ast.AsyncFunctionDef
                                                                    | ast.ClassDef)
                    for n in ast.walk(top)}
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Import | ast.ImportFrom) or id(node) in module_level:
            continue
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
        if all(n.split(".")[0] in LAZY_ALLOWED for n in names):
            continue
        k, comments = node.lineno - 2, []  # the comment lines right above the import
        while k >= 0 and lines[k].strip().startswith("#"):
            comments.append(lines[k].strip())
            k -= 1
        if not any(c.startswith("# here:") for c in comments):
            bad.append(node.lineno)
    return bad


def test_imports_inside_functions_are_heavy_or_explained() -> None:
    bad = [f"{f.relative_to(PKG)}:{line}" for f in _modules() for line in _unexplained_local_imports(f)]
    assert not bad, ("imports inside functions that are not heavy optional parts and carry no "
                     "'# here: <why>' comment (torus_bench/__init__.py):\n" + "\n".join(bad))


def test_the_local_import_check_can_fail(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("def f():\n    import json\n    import mujoco\n\n"
                   "def g():\n    # here: a cycle through the package's __init__\n    # (its second line)\n"
                   "    import json\n\ndef h():\n    # a comment, no reason\n    import json\n")
    assert _unexplained_local_imports(src) == [2, 12]


# Every folder of the package says in its __init__ docstring what lives there and, on a line
# "May import: ...", which parts of torus_bench its modules may import (up to the sentence's end
# or a ';'): part names (model, paths, ...), dotted modules (planning.grip) or "foundation"
# (the top-level modules of rank 0). The check below keeps the line true.
FOUNDATION = tuple(p for p, r in RANK.items() if r == 0)
_MAY_IMPORT = re.compile(r"May import:(.*?)(?:;|\.\s|\.$|$)", re.S)


def _folders() -> list[Path]:
    return sorted({f.parent for f in _modules()})


def may_import(doc: str) -> set[str] | None:
    """The dotted parts of torus_bench (without the prefix) a "May import:" line names, None
    without such a line."""
    m = _MAY_IMPORT.search(doc)
    if m is None:
        return None
    out: set[str] = set()
    for word in re.findall(r"[A-Za-z_][\w.]*\w", m.group(1)):
        word = word.removeprefix("torus_bench.")
        if word == "foundation":
            out.update(FOUNDATION)
        elif (PKG / word.replace(".", "/")).is_dir() or (PKG / (word.replace(".", "/") + ".py")).is_file():
            out.add(word)
    return out


def _resolved_imports(file: Path) -> list[tuple[int, str]]:
    """(line, dotted module without the prefix) of every torus_bench import in `file`, a
    `from torus_bench.planning import kernels` resolved to the module planning.kernels."""
    out = []
    for node in ast.walk(ast.parse(file.read_text(), str(file))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and (
                node.module == "torus_bench" or node.module.startswith("torus_bench.")):
            base = node.module.removeprefix("torus_bench").lstrip(".")
            for a in node.names:
                sub = f"{base}.{a.name}" if base else a.name
                rel = PKG / sub.replace(".", "/")
                out.append((node.lineno, sub if rel.is_dir() or rel.with_suffix(".py").is_file()
                            else base))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name.removeprefix("torus_bench."))
                    for a in node.names if a.name.startswith("torus_bench.")]
    return out


def folder_violations(folder: Path, root: Path = PKG) -> list[str]:
    """What the folder's modules import beyond its "May import:" line (its own folder is always
    allowed, and a top-level folder its own part). The package's own doors, torus_bench/__init__
    and __main__, sit above every layer and are not checked. `root`: the package's folder."""
    init = folder / "__init__.py"
    doc = ast.get_docstring(ast.parse(init.read_text())) or "" if init.is_file() else ""
    allowed = may_import(doc)
    rel = folder.relative_to(root).as_posix()
    if allowed is None:
        return [f"{'torus_bench' if rel == '.' else rel}/__init__.py: no 'May import:' line in its docstring"]
    own = "" if rel == "." else rel.replace("/", ".")
    bad: list[str] = []
    for f in sorted(folder.glob("*.py")):
        if own == "" and f.name in ("__init__.py", "__main__.py"):
            continue
        for line, mod in _resolved_imports(f):
            if own and (mod == own or mod.startswith(own + ".")):
                continue
            if any(mod == a or mod.startswith(a + ".") for a in allowed):
                continue
            msg = (f"{f.relative_to(root)}:{line} imports {mod}, not in its folder's "
                   f"'May import:' ({', '.join(sorted(allowed))})")
            if msg not in bad:
                bad.append(msg)
    return bad


@pytest.mark.parametrize("folder", _folders(), ids=lambda p: p.relative_to(PKG).as_posix())
def test_every_folder_says_what_it_may_import_and_keeps_to_it(folder: Path) -> None:
    init = folder / "__init__.py"
    assert init.is_file(), f"{folder.relative_to(PKG)} has no __init__.py"
    doc = ast.get_docstring(ast.parse(init.read_text())) or ""
    assert len(doc.split()) >= 10, f"{init.relative_to(PKG)}: say what lives here in its docstring"
    bad = folder_violations(folder)
    assert not bad, "\n".join(bad)


def test_the_may_import_check_can_fail(tmp_path: Path) -> None:
    assert may_import("Compute only.\n\nMay import: sim, planning.grip and the foundation "
                      "modules; never report or cli.") == {"sim", "planning.grip", *FOUNDATION}
    assert may_import("Nothing here names its imports.") is None
    assert may_import("May import: torus_bench.errors. Nothing about paths.") == {"errors"}
    src = tmp_path / "m.py"
    src.write_text("from torus_bench.planning import kernels, plan\nimport torus_bench.sim.replay\n")
    assert _resolved_imports(src) == [(1, "planning.kernels"), (1, "planning"), (2, "sim.replay")]
    # a folder whose module imports beyond its line, and one without a line
    layer = tmp_path / "pkg" / "layer"
    layer.mkdir(parents=True)
    (layer / "__init__.py").write_text('"""A layer.\n\nMay import: model, errors."""\n')
    (layer / "a.py").write_text("from torus_bench.model.grip import GRIP_MODELS\n"
                                "from torus_bench.layer.b import x\n"
                                "from torus_bench.planning.pipeline import plan\n")
    assert folder_violations(layer, tmp_path / "pkg") == [
        "layer/a.py:3 imports planning.pipeline, not in its folder's 'May import:' (errors, model)"]
    (layer / "__init__.py").write_text('"""A layer that names nothing."""\n')
    assert folder_violations(layer, tmp_path / "pkg") == [
        "layer/__init__.py: no 'May import:' line in its docstring"]


# What travels together goes as one value (a frozen dataclass, a tuple of kernel arrays), not as
# a long list of loose arguments (issue 21): at most this many parameters per function in these
# layers, counting positional, keyword-only, *args and **kwargs, not a method's self or cls.
MAX_PARAMETERS = 8
PARAMETER_LAYERS = ("planning", "studies")


def _long_signatures(file: Path, limit: int = MAX_PARAMETERS) -> list[tuple[int, str, int]]:
    """(line, name, parameter count) of every function in `file` taking more than `limit`."""
    out = []
    for node in ast.walk(ast.parse(file.read_text(), str(file))):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        a = node.args
        names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
        count = len(names) + (a.vararg is not None) + (a.kwarg is not None)
        if names and names[0] in ("self", "cls"):
            count -= 1
        if count > limit:
            out.append((node.lineno, node.name, count))
    return out


def test_no_function_takes_more_than_eight_parameters() -> None:
    bad = [f"{f.relative_to(PKG)}:{line} {name} takes {count}"
           for f in _modules() if _part(f) in PARAMETER_LAYERS
           for line, name, count in _long_signatures(f)]
    assert not bad, (f"functions of more than {MAX_PARAMETERS} parameters (group what travels "
                     "together into one value):\n" + "\n".join(bad))


def test_the_parameter_check_can_fail(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("def ok(a, b, c, d, e, f, g, h):\n    pass\n\n"
                   "def nine(a, b, c, d, e, f, g, h, i):\n    pass\n\n"
                   "def star(a, b, c, d, e, f, g, *args, **kwargs):\n    pass\n\n"
                   "def kw(a, /, b, *, c, d, e, f, g, h, i=1):\n    pass\n\n"
                   "class C:\n"
                   "    def method(self, a, b, c, d, e, f, g, h):\n        pass\n\n"
                   "    def too_long(self, a, b, c, d, e, f, g, h, i):\n        pass\n\n"
                   "    @classmethod\n"
                   "    def make(cls, a, b, c, d, e, f, g, h):\n        pass\n\n"
                   "def outer():\n"
                   "    def inner(a, b, c, d, e, f, g, h, i, j):\n        pass\n")
    assert sorted(_long_signatures(src)) == [(4, "nine", 9), (7, "star", 9), (10, "kw", 9),
                                             (17, "too_long", 9), (25, "inner", 10)]


def _shadowed_door_names(package: Path, names: list[str]) -> list[str]:
    """Door names that are also a submodule's or subpackage's name: importing that submodule
    (anywhere, first) binds the package attribute to the module, and `from package import name`
    then gives the module instead of the function (seen: planning.solve)."""
    return sorted(n for n in names if (package / f"{n}.py").is_file() or (package / n).is_dir())


@pytest.mark.parametrize("door", ["torus_bench", "torus_bench.planning"])
def test_no_door_name_is_a_submodule(door: str) -> None:
    import importlib

    module = importlib.import_module(door)
    package = Path(module.__file__).parent
    assert _shadowed_door_names(package, list(module.__all__)) == []


def test_the_shadow_check_can_fail(tmp_path: Path) -> None:
    (tmp_path / "solve.py").write_text("")
    (tmp_path / "bounds").mkdir()
    assert _shadowed_door_names(tmp_path, ["solve", "plan", "bounds"]) == ["bounds", "solve"]
