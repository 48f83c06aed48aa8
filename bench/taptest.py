"""Benchmark: what a tap test gives on a stiff chucked tube, and what it costs.

Part: configs/examples/steel_tube.yaml (its 24 FE modes in the FRFs, the 11 kept in
900-4100 Hz the reference). A tap test is simulated as a shop would make it: a hammer at the
references, the radial response at every tool and arm position (18 + 18), 2 Hz lines over
900-4100 Hz, 2 % relative noise, seeds 0-7 (`frf.simulated_frfs`). Per test and seed: the
identification's seconds (one BLAS thread), the modes found, the exact κ_crit of the
identified model (no arm, the case's κ settings, first loss of stability) at 1000, 2000,
3000, 4500, 6000 rpm against the FE model's, and a parametric bootstrap band: ``--boot``
samples of the identified model's FRFs with noise at its misfit (`frf.resampled`), each
identified again; the band is their κ_crit range and its lower end the conservative value.

Tests: ``full`` = references at tool positions 1, 5, 8 (the documented advice), 108 FRFs;
``old`` = references 1, 4, 7 (the former advice: blind to one mode of every n = 3 pair).

The last lines are one summary per test:
``<test>: <FRFs> FRFs, identify <s> s, kappa error <lo> .. <hi> %, band <w> %, lower <= FE at <k>/<n>``.

Run:  .venv/bin/python bench/taptest.py [--tests full old] [--seeds 8] [--boot 10] [--rpm ...]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from thinwall_cli import Exact, KappaScan, build_part, load_case
from thinwall_cli.methods.boundary import speed_result
from thinwall_cli.part.frf import identify, resampled, simulated_frfs
from thinwall_cli.plant.periodic import tube_plant

ROOT = Path(__file__).resolve().parents[1]
BAND = (900.0, 4100.0)
LINES = np.arange(900.0, 4100.0001, 2.0)
TESTS = {"full": (0, 4, 7), "old": (0, 3, 6)}  # 0-based reference tool positions


def kappas(part, rpms, scan) -> np.ndarray:
    model = Exact(tube_plant(part, part.tool, None, None))
    return np.array([speed_result(model, rpm, scan).kappa_crit for rpm in rpms])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tests", nargs="+", default=list(TESTS), choices=list(TESTS))
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--boot", type=int, default=10)
    ap.add_argument("--rpm", type=float, nargs="+", default=[1000, 2000, 3000, 4500, 6000])
    args = ap.parse_args()
    pin = threadpool_limits(limits=1)
    case = load_case(ROOT / "configs" / "examples" / "steel_tube.yaml").case
    work = build_part(case)
    k = case.lobes.kappa
    scan = KappaScan(k.max, k.min, k.scan_points, k.rtol, crossings="first")
    fe = kappas(work.kept_modes, args.rpm, scan)
    print(f"FE, {work.keep} modes {work.kept_modes.omega[0] / (2 * np.pi):.0f}-"
          f"{work.kept_modes.omega[-1] / (2 * np.pi):.0f} Hz: kappa_crit "
          + ", ".join(f"{x:.4g}" for x in fe) + f" N/m at {', '.join(f'{r:g}' for r in args.rpm)} rpm", flush=True)
    summary = []
    for test in args.tests:
        refs = TESTS[test]
        seconds, errors, widths, below = [], [], [], []
        for seed in range(args.seeds):
            frfs = simulated_frfs(work.part, refs, LINES, noise=0.02, seed=seed)
            t0 = time.perf_counter()
            ident = identify(frfs, BAND, work.part.positions)
            seconds.append(time.perf_counter() - t0)
            kid = kappas(ident.part, args.rpm, scan)
            boot = np.array([kappas(identify(resampled(ident, 1000 + b), BAND, work.part.positions).part, args.rpm, scan)
                             for b in range(args.boot)]) if args.boot else kid[None, :]
            lower, upper = np.minimum(boot.min(axis=0), kid), np.maximum(boot.max(axis=0), kid)
            err = kid / fe - 1
            errors.append(err)
            widths.append((upper - lower) / kid)
            below.append(lower <= fe)
            print(f"{test:5s} refs {','.join(str(r + 1) for r in refs):7s} seed {seed}  {len(frfs.face)} FRFs  "
                  f"{seconds[-1]:5.2f} s  {ident.part.n_modes:2d} modes  kappa error "
                  f"{100 * err.min():+6.2f} .. {100 * err.max():+6.2f} %  band {100 * widths[-1].max():5.2f} %  "
                  f"lower <= FE {int(below[-1].sum())}/{len(args.rpm)}", flush=True)
        errors, widths, below = np.array(errors), np.array(widths), np.array(below)
        summary.append(f"{test}: {len(frfs.face)} FRFs, identify {np.median(seconds):.2f} s, kappa error "
                       f"{100 * errors.min():+.2f} .. {100 * errors.max():+.2f} %, band {100 * widths.max():.2f} %, "
                       f"lower <= FE at {int(below.sum())}/{below.size}")
    pin.unregister()
    print()
    for line in summary:
        print(line)


if __name__ == "__main__":
    main()
