"""The package's structure: no import cycles, commands only in hexdrake.commands, imports at module level.

These read the source as text (ast), so they fail on the code as written, whatever is installed.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hexdrake"
#: The runnable names `python -m hexdrake.<name>`: each only calls its command's main.
RUNNABLE = {
    "walk",
    "train",
    "evaluate",
    "findings",
    "attribute",
    "compare",
    "terrain",
    "hexapod",
    "estimator",
    "courses",
}
#: Heavy optional dependencies a function may import on demand (the `bullet` and `ray` extras).
ON_DEMAND = (
    "pybullet",
    "mujoco",
    "ray",
    "hexdrake.physics.bullet",
    "hexdrake.physics.mujoco_block",
    "hexdrake.rl.ppo",
)  # extras, imported where used
#: Commands whose runnable name is a package's __main__ (python -m hexdrake.<name>).
PACKAGE_COMMANDS = {"experiment", "rl"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path) -> list[tuple[str, bool, bool]]:
    """(imported module, inside a function, under TYPE_CHECKING) for every import of the module."""
    tree = ast.parse(path.read_text())
    type_checking = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    in_function = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        for n in ast.walk(node)
        if n is not node
    }
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out += [(t, id(node) in in_function, id(node) in type_checking) for t in targets]
    return out


def test_no_import_cycle_counting_imports_inside_functions():
    modules = _modules()
    graph = {
        name: {t for t, _, tc in _imports(name, path) if t in modules and t != name and not tc}
        for name, path in modules.items()
    }
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name)
    assert len(graph) > 40  # the walk saw the whole package


def test_functions_import_only_optional_heavy_dependencies():
    # The command modules are the exception: each parses its flags before it loads the library, so that --help
    # answers without Drake (tests/test_commands.py checks what their top level loads).
    found = [
        (name, target)
        for name, path in _modules().items()
        if not name.startswith("hexdrake.commands.")
        for target, inside, tc in _imports(name, path)
        if inside and not tc and not target.startswith(ON_DEMAND)
    ]
    assert not found, f"imports inside functions (move them to the module's top): {found}"


def test_parsers_and_mains_live_in_the_commands_package():
    outside = []
    for name, path in _modules().items():
        text = path.read_text()
        tree = ast.parse(text)
        defines_main = any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body)
        uses_argparse = any(t == "argparse" for t, _, _ in _imports(name, path))
        if name.startswith("hexdrake.commands"):
            continue
        short = name.removeprefix("hexdrake.")
        if short in RUNNABLE or short in {f"{n}.__main__" for n in PACKAGE_COMMANDS}:
            assert "from hexdrake.commands." in text and not defines_main, f"{name} must only run its command"
            continue
        if defines_main or uses_argparse:
            outside.append(name)
    assert not outside, f"argparse or main() outside hexdrake.commands: {outside}"


def test_every_command_module_has_a_main_and_its_runnable_name():
    commands = {p.stem for p in (PACKAGE / "commands").glob("*.py")} - {"__init__", "cli"}
    assert commands == RUNNABLE | PACKAGE_COMMANDS
    for name in RUNNABLE:
        assert (PACKAGE / f"{name}.py").is_file()
    for name in PACKAGE_COMMANDS:
        assert (PACKAGE / name / "__main__.py").is_file()


def test_every_command_answers_help(capsys):
    for name in sorted(RUNNABLE | PACKAGE_COMMANDS):
        main = importlib.import_module(f"hexdrake.commands.{name}").main
        with pytest.raises(SystemExit) as exit_info:
            main(["--help"])
        assert exit_info.value.code == 0
        assert f"python -m hexdrake.{name}" in capsys.readouterr().out, name


def _layer_rows() -> dict[str, str]:
    """docs/architecture.md's layer table: package folder -> the text of its row."""
    rows = {}
    for line in (PACKAGE.parent / "docs" / "architecture.md").read_text().splitlines():
        for folder in re.findall(r"`(?:hexdrake/)?([a-z_]+)/`", line):
            if line.startswith("| "):
                rows[folder] = line
    return rows


def test_every_package_docstring_and_the_layer_table_name_every_module_of_the_package():
    rows = _layer_rows()
    missing = []
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        package = init.parent
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        modules = sorted(p.stem for p in package.glob("*.py") if not p.stem.startswith("__"))
        for module in modules:
            if not re.search(rf"\b{module}\b", doc):
                missing.append(f"hexdrake/{package.name}/__init__.py's docstring misses {module}")
            if not re.search(rf"`{module}`", rows.get(package.name, "")):
                missing.append(f"docs/architecture.md's row of {package.name}/ misses `{module}`")
    assert not missing, "\n".join(missing)
