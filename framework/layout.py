"""The closed loop's packed state: named fields in arrays with a leading scenario axis, parameters apart.

Everything a tick reads and writes lives in four arrays, in the spirit of
MuJoCo's ``mjModel`` / ``mjData``; a kernel takes them and little else:

* ``S`` and ``G``, what evolves (``mjData``): float state and scratch, (fields,
  N, nq), and integer state, (fields, N, nv);
* ``P`` and ``K``, the parameters (``mjModel``): floats (fields, N, nq) and
  integers (fields, N, nv), written once by the blocks (their ``write``) and
  handed to the kernels read-only (numba refuses to compile a write to them).

In the float arrays, configuration fields (y, x̂1, q, ...) use all nq
entries, tangent fields (q̇, τ, gains, ...) the first nv, scalar fields (time
steps, fault times, ...) the first; in the integer arrays, per degree of
freedom integers (the joint layout, saturation counts) use all nv entries,
per scenario integers and flags (kinds, counts, STOPPED) the first.

Field-major order makes ``S[SF.Q]`` an (N, nq) C-contiguous matrix, which is
the column-per-scenario matrix ``pin.abaInParallel`` reads, and ``S[SF.Q, 0]``
the vector ``pin.aba`` reads for N = 1. A single run is N = 1.

Each kernel module declares the fields its block owns, next to its kernels,
as ``FLOAT_FIELDS`` and ``INTEGER_FIELDS``: (role, names) pairs in order,
the role one of

* ``parameter``: in P or K, written by the block, read by the kernels;
* ``state``: in S or G, what evolves during a run; :meth:`State.clear` zeroes it (a reset), and the kernels
  start from zero (an observer's first step after a reset sets up its own initial values);
* ``scratch``: in S or G, the values a tick passes between its kernels; zeroed with the state.

This module only concatenates the declarations, in the order of
``KERNEL_MODULES``, into the named tuples ``SF`` and ``GF`` (state and scratch)
and ``PF`` and ``KF`` (parameters), whose attributes numba reads as
compile-time constants (``S[SF.Q, n, i]``, ``P[PF.KP, n, j]``). The
declarations are read from the kernel modules' source as literals, so this
module imports none of them (the kernels import it). Python code reads the
rows through the views of :class:`State` (``state.T[SF.V, n]`` is scenario
n's q̇, nv wide; ``state.params.T[PF.KP, n]`` its K_e).
"""

from __future__ import annotations

import ast
from collections import namedtuple
from pathlib import Path
from typing import Any

import numpy as np

#: The kernel modules whose declarations make up the state, in this order (framework/kernels/).
KERNEL_MODULES = ("lie", "tick", "sensor", "uncertainty", "rk4", "observers", "adaptation", "controllers")
ROLES = ("parameter", "state", "scratch")


def _declarations(module: str) -> dict[str, tuple[tuple[str, str], ...]]:
    """The FLOAT_FIELDS and INTEGER_FIELDS literals of framework/kernels/MODULE.py."""
    source = (Path(__file__).resolve().parent / "kernels" / f"{module}.py").read_text(encoding="utf-8")
    found: dict[str, tuple[tuple[str, str], ...]] = {"FLOAT_FIELDS": (), "INTEGER_FIELDS": ()}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if name in found:
                found[name] = ast.literal_eval(node.value)
    return found


def _concatenate(kind: str, group: str, parameters: bool) -> tuple[Any, dict[str, str]]:
    """The named tuple of every module's ``kind`` fields of the parameter role (``parameters``) or of the others
    (state and scratch), and each field's owner."""
    names: list[str] = []
    owners: dict[str, str] = {}
    for module in KERNEL_MODULES:
        for role, listed in _declarations(module)[kind]:
            if role not in ROLES:
                raise ValueError(f"framework/kernels/{module}.py: role {role!r} is not one of {ROLES}")
            if (role == "parameter") != parameters:
                continue
            for name in listed.split():
                if name in owners or name in _ALL:
                    raise ValueError(f"field {name} declared twice (by {owners.get(name) or _ALL[name]} and "
                                     f"{module})")
                owners[name] = module
                names.append(name)
    _ALL.update(owners)
    return namedtuple(group, names)(*range(len(names))), owners


_ALL: dict[str, str] = {}  # every field's owner, across the four groups (a name is declared once)
#: The state and scratch fields: floats (configurations nq wide, tangent vectors nv wide, scalars 1 wide) and
#: integers (per degree of freedom nv wide, per scenario 1 wide).
SF, FLOAT_OWNERS = _concatenate("FLOAT_FIELDS", "State", False)
GF, INTEGER_OWNERS = _concatenate("INTEGER_FIELDS", "IntegerState", False)
#: The parameter fields, floats and integers, read-only in the kernels.
PF, PARAMETER_OWNERS = _concatenate("FLOAT_FIELDS", "Parameter", True)
KF, FLAG_OWNERS = _concatenate("INTEGER_FIELDS", "IntegerParameter", True)

# Rows of the log block L, (7, ticks, N, nq), in SimulationLog's order; tangent series in the first nv columns.
LOG_Q, LOG_V, LOG_Y, LOG_X2, LOG_Z, LOG_TAU, LOG_E = range(7)



def _owned(fields: Any, owners: dict[str, str], module: str) -> np.ndarray:
    """The indices of ``module``'s fields in ``fields``."""
    return np.array([i for i, name in enumerate(fields._fields) if owners[name] == module], dtype=np.int64)


_EVOLVING = {module: (_owned(SF, FLOAT_OWNERS, module), _owned(GF, INTEGER_OWNERS, module))
             for module in KERNEL_MODULES}


#: The state's fields come first in the packed buffers of :class:`State` (``packed``), the parameters' after them.
STATE_FLOATS, STATE_INTEGERS = len(SF), len(GF)


class Rows:
    """A float array ``S`` (fields, N, nq) and an integer array ``G`` (fields, N, nv) of N scenarios, zero-filled
    (or the given ones).

    Views for Python code, indexed by the fields: ``C`` (fields, N, nq) and ``T`` (fields, N, nv) of the floats
    ``S``, ``P`` (fields, N) their scalars; ``J`` (fields, N, nv) is the integers ``G`` themselves and ``I``
    (fields, N) their scalars.
    """

    def __init__(self, floats: int, integers: int, size: int, nq: int, nv: int,
                 arrays: tuple[np.ndarray, np.ndarray] | None = None):
        self.size, self.nq, self.nv = size, nq, nv
        self.S: np.ndarray
        self.G: np.ndarray
        self.S, self.G = arrays if arrays is not None else (
            np.zeros((floats, size, nq)), np.zeros((integers, size, nv), dtype=np.int64))
        self.C, self.T, self.P = self.S, self.S[:, :, :nv], self.S[:, :, 0]
        self.J, self.I = self.G, self.G[:, :, 0]


class State(Rows):
    """What N scenarios of one joint layout (nq, nv) evolve (S, G: fields SF, GF), and their parameters
    (``params``, a :class:`Rows` of fields PF, KF), zero-filled.

    The floats S and P are the two ends of one buffer, the integers G and K of another (``packed``): an entry
    point of the kernels that takes these two instead of the four (kernels/tick.py) costs two arrays to unbox
    where it would cost four.

    Args:
        size: Number of scenarios N ≥ 1.
        nq: Configuration width.
        nv: Tangent width.
    """

    def __init__(self, size: int, nq: int, nv: int):
        floats = np.zeros((len(SF) + len(PF), size, nq))
        integers = np.zeros((len(GF) + len(KF), size, nv), dtype=np.int64)
        self.packed = (floats, integers)
        super().__init__(len(SF), len(GF), size, nq, nv, (floats[:STATE_FLOATS], integers[:STATE_INTEGERS]))
        self.params = Rows(len(PF), len(KF), size, nq, nv, (floats[STATE_FLOATS:], integers[STATE_INTEGERS:]))
        self._P, self._K = self.params.S.view(), self.params.G.view()
        self._P.flags.writeable = self._K.flags.writeable = False  # what the kernels get: theirs to read only

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(S, G, P, K), in the order the kernels take them; P and K read-only views of the parameters."""
        return self.S, self.G, self._P, self._K

    def clear(self, *modules: str) -> None:
        """Zero the state and scratch fields of every scenario that the kernel ``modules`` own (a reset of their
        blocks; every module's if none is named). The parameters stay as written."""
        for module in modules or KERNEL_MODULES:
            floats, integers = _EVOLVING[module]
            self.S[floats] = 0.0
            self.G[integers] = 0
