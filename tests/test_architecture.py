"""The layout rules that import-linter does not check (no private name crosses a package), and
the script façade."""
import ast
from pathlib import Path

import numpy as np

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


def test_the_facade_gives_a_boundary_as_the_lower_layers_do():
    """The script façade of thinwall_cli/__init__.py (load a case, build the part and the
    plant, a boundary at a speed) gives what the modules behind it give."""
    import thinwall_cli as tw
    from thinwall_cli.methods.boundary import boundary_at_speed
    from thinwall_cli.methods.exact.search import Exact
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant
    from thinwall_cli.studies.lobes import kappa_scan

    path = ROOT / "configs" / "paper" / "fig_4_1.yaml"
    loaded = tw.load_case(path)
    plant = tw.build_plant(loaded.case, tw.build_part(loaded.case), "passive_arm")
    b = tw.boundary_at_speed(tw.Exact(plant), 1500.0, tw.kappa_scan(loaded.case))
    case = load_case(path).case
    ref = boundary_at_speed(Exact(plant_variant(build_workpiece(case), "passive_arm", arm_of(case))), 1500.0,
                            kappa_scan(case))
    assert b.certified and 0 < b.kappa_crit < np.inf and b.kappa_crit == ref.kappa_crit
    assert b.chatter_hz == ref.chatter_hz
