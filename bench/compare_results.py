"""Compare two thinwall result files dataset by dataset.

Every group, dataset and attribute of either file is compared: datasets bit for bit
(shape, dtype and values; NaN equals NaN), numeric attributes bit for bit, text
attributes as text. Left out: the provenance attributes (package versions, the time
written, the case file's text, path and hash) and the measured design times
(``design_time_s``), which no rerun repeats. Prints one line per difference and a last
line ``identical: <n> datasets, <m> attributes`` or ``DIFFERENT: <k> differences``; exit
code 1 when they differ.

Run:  .venv/bin/python bench/compare_results.py OLD.h5 NEW.h5 [--no-text] [--ignore NAME ...]
"""
from __future__ import annotations

import argparse
import sys

import h5py
import numpy as np

# measured wall times (s) of a design: a rerun never repeats them
TIMINGS = {"design_time_s"}
PROVENANCE = {"thinwall_version", "numpy_version", "scipy_version", "control_version", "skfem_version",
              "h5py_version", "written_utc", "case_file", "case_text", "case_sha256"}


def _walk(f: h5py.File) -> dict:
    """path -> ("group" | dataset array, attributes) for every object of the file."""
    out = {"/": ("group", dict(f.attrs))}

    def visit(name, obj):
        out["/" + name] = ("group" if isinstance(obj, h5py.Group) else obj[()], dict(obj.attrs))

    f.visititems(visit)
    return out


def _same(a, b) -> bool:
    if isinstance(a, bytes | str) or isinstance(b, bytes | str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":
        return bool(np.array_equal(a, b, equal_nan=True)) and bool(np.all(np.signbit(a.real) == np.signbit(b.real)))
    return bool(np.array_equal(a, b))


def compare(old: str, new: str, text: bool = True, ignore: set[str] = frozenset()) -> tuple[list[str], int, int]:
    """The differences between two result files, and the numbers of datasets and
    attributes compared."""
    with h5py.File(old, "r") as fa, h5py.File(new, "r") as fb:
        a, b = _walk(fa), _walk(fb)
    diffs, datasets, attrs = [], 0, 0
    skip = set(ignore) | TIMINGS
    for path in sorted(set(a) | set(b)):
        if path.rsplit("/", 1)[-1] in skip:
            continue
        if path not in a or path not in b:
            diffs.append(f"{path}: only in {'new' if path not in a else 'old'}")
            continue
        (va, aa), (vb, ab) = a[path], b[path]
        if not (isinstance(va, str) and va == "group") or not (isinstance(vb, str) and vb == "group"):
            datasets += 1
            if not _same(va, vb):
                diffs.append(f"{path}: dataset differs ({np.shape(va)} {getattr(va, 'dtype', '')} vs "
                             f"{np.shape(vb)} {getattr(vb, 'dtype', '')})")
        for key in sorted(set(aa) | set(ab)):
            if key in PROVENANCE or key in skip:
                continue
            if key not in aa or key not in ab:
                diffs.append(f"{path} @{key}: only in {'new' if key not in aa else 'old'}")
                continue
            x, y = aa[key], ab[key]
            is_text = isinstance(x, bytes | str)
            if is_text and not text:
                continue
            attrs += 1
            if not _same(x, y):
                diffs.append(f"{path} @{key}: {x!r:.80} vs {y!r:.80}")
    return diffs, datasets, attrs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--no-text", action="store_true", help="compare numeric attributes only")
    ap.add_argument("--ignore", nargs="*", default=[], help="attribute names to leave out")
    args = ap.parse_args()
    diffs, datasets, attrs = compare(args.old, args.new, text=not args.no_text, ignore=set(args.ignore))
    for d in diffs:
        print(d)
    print(f"DIFFERENT: {len(diffs)} differences" if diffs else f"identical: {datasets} datasets, {attrs} attributes")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
