"""Imports run downward only: a package imports nothing from a layer above its own (the README's layout)."""
import ast

from tests.cli import ROOT

# lowest first; a module may import from its own layer's other packages only where listed beside
LAYERS = [["config_error"], ["opponents"], ["envs", "agents", "loggers"], ["rewards"], ["curriculum", "adapters"],
          ["sweeps", "results"], ["hydra_plugins"], ["run", "compare", "replay"]]
LEVEL = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def imports(path):
    """Every project module a file imports (top-level names), at any depth in the file."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module.split(".")[0]


def test_no_package_imports_one_above_it_or_beside_it():
    back = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in (".venv", "tests", "benchmarks", "runs") or rel.parts[0].endswith(".egg-info"):
            continue
        here = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        assert here in LEVEL, f"{rel}: a package the layout does not place; add it to LAYERS and the README"
        for name in imports(path):
            if name in LEVEL and name != here and LEVEL[name] >= LEVEL[here]:
                back.append(f"{rel} imports {name}")
    assert not back, back


def test_the_check_sees_a_back_arrow(tmp_path):
    bad = tmp_path / "x.py"
    bad.write_text("def f():\n    from curriculum.samplers import column_kinds\n")
    assert "curriculum" in set(imports(bad)) and LEVEL["curriculum"] > LEVEL["loggers"]
