from pathlib import Path

import pytest

from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


@pytest.fixture(scope="session")
def paper_case():
    return load_case(CONFIGS / "paper" / "table_3_2.yaml").case


@pytest.fixture(scope="session")
def paper_work(paper_case):
    return build_workpiece(paper_case)
