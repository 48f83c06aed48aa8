"""The tap test of configs/examples/tap_test.yaml: the fig 4.1 tube's first 7 FE modes measured as a
user would on the machine, written as UFF type 58 (configs/examples/parts/paper_tube_tap.uff).

A hammer at tool positions 1, 4 and 7 (0°, 60°, 120° from position 1: three references see
both modes of this tube's pairs, n = 1 and 2, and its n = 3 modes, split by the jaws into
separate poles; they would miss one mode of an unsplit n = 3 or 6 pair; two 60° apart leave
the 59 Hz pair's second mode at 12 % of the first and κ_crit 2-4 % off), responses radial at the 18 tool
positions (UFF nodes 1-18) and the 18 arm positions (nodes 101-118), 30-140 Hz every 0.2 Hz,
2 % relative noise (seed 0).

Run: .venv/bin/python docs/scripts/synthetic_tap_test.py configs/examples/parts/paper_tube_tap.uff
"""
import sys
from pathlib import Path

import numpy as np

from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.part.frf import simulated_frfs, write_uff

case = load_case(Path(__file__).resolve().parents[2] / "configs" / "paper" / "fig_4_1.yaml").case
part = build_workpiece(case).part.truncate(7)
frfs = simulated_frfs(part, (0, 3, 6), np.arange(30.0, 140.0001, 0.2), noise=0.02, seed=0)
write_uff(sys.argv[1], frfs, range(1, 19), range(101, 119))
print(f"wrote {sys.argv[1]}: {len(frfs.face)} FRFs, {frfs.frequency_hz.size} lines")
