"""The house: four floors, every import pointing down, no import circle, nothing hidden in a string.

Floors (README, "Layout"): ``dogwalk_env`` (simulator) < ``dogwalk_policies`` (controllers, the runner) <
``dogwalk_baselines`` (the baseline, RL training) < ``dogwalk`` (the application). The graph is read
from the sources with ``ast`` (every import statement, also those inside functions), so a lazy import
cannot hide an upward arrow. Run alone: ``python -m pytest tests/test_layout.py``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Import name -> (folder, floor).
PACKAGES = {"dogwalk_env": ("dogwalk_env", 0), "dogwalk_policies": ("policies", 1),
            "dogwalk_baselines": ("baselines", 2), "dogwalk": ("dogwalk", 3)}
#: Files allowed over the size limit, with the reason (README, "Layout").
LONG_FILES: dict[str, str] = {}
MAX_LINES = 520  # "about 500" (issue 10); a longer file must be named in LONG_FILES with its reason


def _modules() -> dict[str, Path]:
    out = {}
    for name, (folder, _) in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [name, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _floor(module: str) -> int | None:
    top = module.split(".")[0]
    return PACKAGES[top][1] if top in PACKAGES else None


def _target(name: str) -> str:
    """The project module an imported dotted name lands in (its longest known prefix)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in MODULES:
            return ".".join(parts[:k])
    return name


def _imports(module: str, path: Path) -> list[tuple[str, int]]:
    """(imported project module, line) for every import in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for n in names:
            if _floor(n) is not None:
                found.append((_target(n), node.lineno))
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_every_arrow_points_down() -> None:
    upward = [f"{MODULES[m].relative_to(ROOT)}:{line} imports {t} (floor {_floor(t)} > {_floor(m)})"
              for m, edges in GRAPH.items() for t, line in edges if _floor(t) > _floor(m)]
    assert not upward, "\n".join(upward)


def test_no_import_circle() -> None:
    edges = {m: sorted({t for t, _ in e if t != m}) for m, e in GRAPH.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in edges.get(m, []):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_no_module_named_in_a_string() -> None:
    """A project module named in a string ("pkg.module:factory", import_module("pkg...")) hides an import
    from readers and from this test. (Optional third-party modules may be imported by name.)"""
    hidden = []
    for m, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                text = node.value.strip()
                head = text.split(":")[0]
                if " " not in text and _floor(head) is not None and head in MODULES and (":" in text or head != text.split(".")[0]):
                    hidden.append(f"{path.relative_to(ROOT)}:{node.lineno} {text!r}")
    assert not hidden, hidden


def test_the_simulator_needs_no_upper_floor_installed() -> None:
    """Importing dogwalk_env loads nothing of the floors above (checked in this process's modules)."""
    import subprocess

    code = ("import sys, dogwalk_env, dogwalk_env.batched; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dogwalk', 'dogwalk_policies', 'dogwalk_baselines')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.strip() == "[]"


def test_pyproject_installs_every_package_under_its_floor_name() -> None:
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    on_disk = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    assert on_disk <= listed
    # The rest are data folders (no Python in them), listed so setuptools ships their package data
    # without its "package would be ignored" warning.
    for name in listed - on_disk:
        top, *rest = name.split(".")
        folder = ROOT / cfg.get("package-dir", {}).get(top, top) / Path(*rest)
        assert folder.is_dir() and not list(folder.glob("*.py")), name
    assert cfg["package-dir"] == {"dogwalk_policies": "policies", "dogwalk_baselines": "baselines"}
    assert not {"policies", "baselines"} & {p.split(".")[0] for p in listed}  # no generic top-level names


def test_files_stay_small() -> None:
    long = {str(p.relative_to(ROOT)): n for p in MODULES.values()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert set(long) <= set(LONG_FILES), long


def test_the_graph_is_read() -> None:
    """The test above is not vacuous: known arrows are in the graph."""
    assert any(t == "dogwalk_env.batched" for t, _ in GRAPH["dogwalk_policies.runner"])
    assert any(_floor(t) == 2 for t, _ in GRAPH["dogwalk.registry"])
    assert len(MODULES) > 30
