"""HDF5 result files (layout: docs/result-file.md).

A result is a tree of plain dicts: a key holding an array (or number) is a dataset, a key
holding a dict is a group, and the key ``"@attrs"`` holds a group's attributes. Writes are
atomic: the file (or a copy of the existing one) is built under a temporary name in the same
directory and renamed over the target, so a crash never leaves a half-written result.
Root attributes record provenance: the latest case text, versions and time; each top-level
group carries the SHA-256 of the case text it was computed from (``case_sha256``), so a group
left from an earlier version of the case is recognisable.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import h5py
import numpy as np

from thinwall_cli.errors import ResultFileError, ResultLocked

ATTRS = "@attrs"


def versions() -> dict[str, str]:
    import control
    import scipy
    import skfem

    from thinwall_cli import __version__

    return {
        "thinwall_version": __version__,
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "control_version": control.__version__,
        "skfem_version": skfem.__version__,
        "h5py_version": h5py.__version__,
    }


def _write_tree(group: h5py.Group, tree: dict) -> None:
    for key, value in tree.items():
        if key == ATTRS:
            for k, v in value.items():
                group.attrs[k] = v
        elif isinstance(value, dict):
            _write_tree(group.create_group(key), value)
        else:
            group.create_dataset(key, data=np.asarray(value))


def write_result(path, tree: dict, case_text: str, case_file: str) -> Path:
    """Write (or replace) the groups of ``tree`` in the result file ``path``.

    Keys of ``tree`` are group paths (``"modes"``, ``"lobes/no_arm"``); groups already in the
    file and not named are kept, so the studies of one case accumulate in one file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a result file is an ordinary file
    try:
        if path.exists():
            shutil.copy2(path, tmp)
            mode = "a"
        else:
            mode = "w"
        digest = hashlib.sha256(case_text.encode()).hexdigest()
        with h5py.File(tmp, mode) as f:
            for key, sub in tree.items():
                if key in f:
                    del f[key]
                parent, _, name = key.rpartition("/")
                _write_tree(f.require_group(parent) if parent else f, {name: sub})
                f[key].attrs["case_sha256"] = digest  # the case text this group came from
            f.attrs["case_text"] = case_text
            f.attrs["case_sha256"] = digest
            f.attrs["case_file"] = case_file
            for k, v in versions().items():
                f.attrs[k] = v
            f.attrs["written_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def result_lock(path):
    """Hold ``<result>.lock`` (O_EXCL, with our pid) while a command writes ``path``: a
    second writer is refused with `ResultLocked` instead of racing. A lock left by a process
    that no longer runs is taken over."""
    lock = Path(path).with_name(Path(path).name + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and _alive(pid):
                raise ResultLocked(f"{path}: expected no other writer; found process {pid} writing it "
                                   f"(lock {lock}; remove it if that process is gone)") from None
            lock.unlink(missing_ok=True)
    else:
        raise ResultLocked(f"{path}: could not take the lock {lock}")
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        yield
    finally:
        lock.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read(obj):
    if isinstance(obj, h5py.Dataset):
        value = obj[()]
        return value.decode() if isinstance(value, bytes) else value
    out = {key: _read(obj[key]) for key in obj}
    if obj.attrs:
        out[ATTRS] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in obj.attrs.items()}
    return out


def check_result(path, hint: str | None = None) -> None:
    """Raise `ResultFileError` (one sentence naming the file, what is wrong and ``hint``)
    unless ``path`` is an HDF5 file that opens and that thinwall wrote."""
    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: expected a thinwall HDF5 result file; found no such file")
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise ResultFileError(f"{path}: expected a readable thinwall HDF5 result file; found {exc.strerror or exc}") from None
    if not is_hdf5:
        raise ResultFileError(f"{path}: expected a thinwall HDF5 result file; found a file that is not HDF5"
                              + (f"; {hint}" if hint else ""))
    try:
        with h5py.File(path, "r") as f:
            ours = "thinwall_version" in f.attrs and "case_sha256" in f.attrs
    except OSError as exc:
        raise ResultFileError(f"{path}: expected a thinwall HDF5 result file; found a damaged HDF5 file ({exc}); "
                              f"{hint or 'rerun the command that wrote it'}") from None
    if not ours:
        raise ResultFileError(f"{path}: expected a thinwall HDF5 result file; found an HDF5 file thinwall did not "
                              "write (no thinwall_version and case_sha256 attributes)" + (f"; {hint}" if hint else ""))


def read_result(path, group: str | None = None) -> dict | None:
    """Read a result file.

    Parameters
    ----------
    path : path
        A thinwall HDF5 result (docs/result-file.md).
    group : str, optional
        One group path (``"lobes/no_arm"``); None reads the whole file.

    Returns
    -------
    dict or None
        Groups as dicts, datasets as arrays or scalars, attributes under ``"@attrs"``;
        None when ``group`` is absent.
    """
    check_result(path)
    try:
        with h5py.File(path, "r") as f:
            if group is None:
                return _read(f)
            return _read(f[group]) if group in f else None
    except (OSError, KeyError, RuntimeError) as exc:  # a damaged dataset inside a file that opens
        raise ResultFileError(f"{path}: expected a thinwall HDF5 result file; found a damaged one ({exc}); "
                              "rerun the command that wrote it") from None
