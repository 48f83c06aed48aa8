"""The layout rules that import-linter does not check: no private name crosses a package."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _package_of(module: str) -> str:
    """thinwall_cli.methods.exact.search -> thinwall_cli.methods.exact (a module's package)."""
    return module.rsplit(".", 1)[0]


def _private_imports(path: Path, module: str | None):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("thinwall_cli"):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    source_package = node.module if (ROOT / Path(*node.module.split(".")) / "__init__.py").exists() \
                        else _package_of(node.module)
                    if module is None or _package_of(module) != source_package:
                        yield f"{path.relative_to(ROOT)}:{node.lineno}: {alias.name} from {node.module}"


def test_no_private_name_is_imported_across_packages():
    found = []
    for path in sorted((ROOT / "thinwall_cli").rglob("*.py")):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        found += _private_imports(path, module)
    for folder in ("bench", "docs/scripts"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            found += _private_imports(path, None)
    assert not found, "private names imported across packages:\n" + "\n".join(found)
