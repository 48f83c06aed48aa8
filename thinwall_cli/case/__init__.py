"""Case files: the schema of every section (schema.py), loading with strict YAML and
messages naming file, key path and line (load.py, messages.py), cross-section checks
(checks.py). `thinwall_cli.load_case` also checks the part files a case names."""
from thinwall_cli.case.load import LoadedCase, load_case, parse_case
from thinwall_cli.case.schema import Case

__all__ = ["Case", "LoadedCase", "load_case", "parse_case"]
