"""The errors thinwall raises on purpose, in one hierarchy.

``ThinwallError`` is the root. ``InputError`` and its subclasses are what the user gave:
their message names the file (and key path), what was expected and what was found, and the
command line answers them with exit code 2 and nothing written (`cli.common.input_errors`
translates them, in one place). The numerical errors keep `ArithmeticError` as a base, so
code that treats "no answer here" alike may catch that:

- `PrecisionLimit`: double precision cannot resolve a count, a multiplier or a series;
- `DesignFailed`: a controller design found no controller meeting its conditions;
- `NoSteadyState`: the closed loop is unstable, so a steady response does not exist.
"""
from __future__ import annotations


class ThinwallError(Exception):
    """Root of every error thinwall raises on purpose."""


class InputError(ThinwallError):
    """What the user gave cannot be used; ``str()`` is the message (exit code 2)."""


class CaseError(InputError):
    """A case file that cannot be used: file, key path, line, expected, found."""


class PartFileError(InputError, ValueError):
    """A part file (mesh, modal file, UFF) that cannot be used."""


class MeshFileError(PartFileError):
    """A mesh file that cannot be used as a part."""


class ModalFileError(PartFileError):
    """A modal file that cannot be used as a part."""


class FrfFileError(PartFileError):
    """A UFF file of FRFs that cannot be used as a part or a tool."""


class ResultFileError(InputError, ValueError):
    """A file that is not a readable thinwall result: not HDF5, damaged, or not ours."""


class ResultLocked(InputError):
    """Another live process holds the lock of a result file."""


class PrecisionLimit(ThinwallError, ArithmeticError):
    """Double precision cannot resolve the quantity asked for."""


class DesignFailed(ThinwallError, ArithmeticError):
    """A controller design found no controller meeting its conditions."""


class NoSteadyState(ThinwallError, ArithmeticError):
    """The closed loop is unstable: a steady response does not exist."""


class WorkerDied(ThinwallError, RuntimeError):
    """A worker process of a parallel sweep died (killed, out of memory)."""
