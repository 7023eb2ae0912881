"""The code's shape (issue 22): no module reads another module's private names, and no
module grows past what one idea needs."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "ancf_opt"

PUBLIC_DESPITE_UNDERSCORE = {("os", "_exit")}
"""Standard-library names that are public API although they start with an underscore."""

MAX_MODULE_LINES = 450


def _private_names_defined(tree: ast.AST) -> set[str]:
    """Private names a module defines: functions, classes, methods, attributes set on
    self or cls, class-level assignments."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


def test_no_module_reads_another_modules_private_names():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        own = _private_names_defined(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                found += [f"{path.relative_to(PACKAGE)}:{node.lineno}: imports {a.name}"
                          for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                    and not node.attr.startswith("__") and node.attr not in own:
                base = ast.unparse(node.value)
                if (base, node.attr) not in PUBLIC_DESPITE_UNDERSCORE:
                    found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: "
                                 f"{base}.{node.attr}")
    assert not found, "private names read across modules:\n" + "\n".join(found)


def test_no_module_is_longer_than_one_idea_needs():
    long = {str(path.relative_to(PACKAGE)): len(path.read_text().splitlines())
            for path in sorted(PACKAGE.rglob("*.py"))}
    assert {k: v for k, v in long.items() if v > MAX_MODULE_LINES} == {}


MAX_CLASS_LINES = 250

def test_no_class_grows_past_its_limit():
    sizes = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                sizes[f"{path.relative_to(PACKAGE)}:{node.name}"] = \
                    node.end_lineno - node.lineno + 1
    too_long = {name: size for name, size in sizes.items()
                if size > MAX_CLASS_LINES}
    assert too_long == {}


def test_ci_runs_exactly_the_readmes_install_and_test_command():
    readme = (PACKAGE.parent / "README.md").read_text()
    block = readme.split("Install and test", 1)[1].split("```bash\n", 1)[1].split("\n```", 1)[0]
    ci = (PACKAGE.parent / ".ci" / "run").read_text().splitlines()
    assert block.strip() in [line.strip() for line in ci]
    assert "slow or not slow" in block   # the full set: CI deselects nothing
