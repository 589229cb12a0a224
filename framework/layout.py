"""The closed loop's packed state: named fields in two arrays with a leading scenario axis.

Everything a tick reads and writes lives in two arrays, in the spirit of
MuJoCo's ``mjModel`` / ``mjData``; a kernel takes them and little else:

* ``S``, float, (fields, N, nq): one row of nq entries per field and
  scenario. Configuration fields (y, x̂1, q, ...) use all nq entries,
  tangent fields (q̇, τ, gains, ...) the first nv, scalar fields (time
  steps, fault times, ...) the first;
* ``G``, int64, (fields, N, nv): per degree of freedom integers (the joint
  layout, saturation counts) and, in their first entry, per scenario
  integers and flags (kinds, counts, STOPPED).

Field-major order makes ``S[Q]`` an (N, nq) C-contiguous matrix, which is
the column-per-scenario matrix ``pin.abaInParallel`` reads, and ``S[Q, 0]``
the vector ``pin.aba`` reads for N = 1. A single run is N = 1.

Each kernel module declares the fields its block owns, next to its kernels,
as ``FLOAT_FIELDS`` and ``INTEGER_FIELDS``: (role, names) pairs in order,
the role one of

* ``parameter``: written once by the block (its ``write``), read by the kernels, never changed by them;
* ``state``: what evolves during a run; :meth:`State.clear` zeroes it (a reset), and the kernels start
  from zero (an observer's first step after a reset sets up its own initial values);
* ``scratch``: the values a tick passes between its kernels; zeroed with the state.

This module only concatenates the declarations, in the order of
``KERNEL_MODULES``, into the named tuples ``SF`` and ``GF``, whose
attributes numba reads as compile-time constants (``S[SF.Q, n, i]``). The
declarations are read from the kernel modules' source as literals, so this
module imports none of them (the kernels import it). Python code reads the
rows through the views of :class:`State` (``state.T[SF.V, n]`` is scenario
n's q̇, nv wide).
"""

from __future__ import annotations

import ast
from collections import namedtuple
from pathlib import Path
from typing import Any

import numpy as np

#: The kernel modules whose declarations make up the state, in this order (framework/kernels/).
KERNEL_MODULES = ("lie", "tick", "sensor", "uncertainty", "rk4", "observers", "controllers")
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


def _concatenate(kind: str, group: str) -> tuple[Any, dict[str, tuple[int, ...]], dict[str, str]]:
    """The named tuple of every module's ``kind`` fields, the indices of each role, and each field's owner."""
    names: list[str] = []
    roles: dict[str, list[int]] = {role: [] for role in ROLES}
    owners: dict[str, str] = {}
    for module in KERNEL_MODULES:
        for role, listed in _declarations(module)[kind]:
            if role not in ROLES:
                raise ValueError(f"framework/kernels/{module}.py: role {role!r} is not one of {ROLES}")
            for name in listed.split():
                if name in owners:
                    raise ValueError(f"field {name} declared by both {owners[name]} and {module}")
                owners[name] = module
                roles[role].append(len(names))
                names.append(name)
    return namedtuple(group, names)(*range(len(names))), {r: tuple(i) for r, i in roles.items()}, owners


#: The float fields (configurations nq wide, tangent vectors nv wide, scalars 1 wide).
SF, FLOAT_ROLES, FLOAT_OWNERS = _concatenate("FLOAT_FIELDS", "Float")
#: The integer fields (per degree of freedom nv wide, per scenario 1 wide).
GF, INTEGER_ROLES, INTEGER_OWNERS = _concatenate("INTEGER_FIELDS", "Integer")

# Rows of the log block L, (7, ticks, N, nq), in SimulationLog's order; tangent series in the first nv columns.
LOG_Q, LOG_V, LOG_Y, LOG_X2, LOG_Z, LOG_TAU, LOG_E = range(7)



def _evolving(fields: Any, roles: dict[str, tuple[int, ...]], owners: dict[str, str], module: str) -> np.ndarray:
    """The indices of ``module``'s state and scratch fields."""
    rows = set(roles["state"] + roles["scratch"])
    return np.array([i for i, name in enumerate(fields._fields) if i in rows and owners[name] == module],
                    dtype=np.int64)


_EVOLVING = {module: (_evolving(SF, FLOAT_ROLES, FLOAT_OWNERS, module), _evolving(GF, INTEGER_ROLES, INTEGER_OWNERS,
                                                                                    module))
             for module in KERNEL_MODULES}


class State:
    """The two arrays of N scenarios of one joint layout (nq, nv), zero-filled.

    Views for Python code, indexed by the same fields: ``C`` (fields, N, nq)
    and ``T`` (fields, N, nv) of ``S``, ``P`` (fields, N) its scalars; ``J``
    (fields, N, nv) is ``G`` itself and ``I`` (fields, N) its scalars.

    Args:
        size: Number of scenarios N ≥ 1.
        nq: Configuration width.
        nv: Tangent width.
    """

    def __init__(self, size: int, nq: int, nv: int):
        self.size, self.nq, self.nv = size, nq, nv
        self.S = np.zeros((len(SF), size, nq))
        self.G = np.zeros((len(GF), size, nv), dtype=np.int64)
        self.C, self.T, self.P = self.S, self.S[:, :, :nv], self.S[:, :, 0]
        self.J, self.I = self.G, self.G[:, :, 0]

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(S, G), in the order the kernels take them."""
        return self.S, self.G

    def clear(self, *modules: str) -> None:
        """Zero the state and scratch fields of every scenario that the kernel ``modules`` own (a reset of their
        blocks; every module's if none is named). The parameters stay as written."""
        for module in modules or KERNEL_MODULES:
            floats, integers = _EVOLVING[module]
            self.S[floats] = 0.0
            self.G[integers] = 0
