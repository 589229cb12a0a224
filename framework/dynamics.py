"""The Pinocchio calls of a tick, for N ≥ 1 scenarios: the only place the loop meets rigid-body dynamics.

For one scenario, ``pin.aba`` / ``pin.rnea``. For N scenarios of one model, a
``pin.ModelPool`` and ``pin.abaInParallel`` / ``pin.rneaInParallel``, which
compute the same numbers as the single calls, bit for bit (tests/test_batches.py
checks it). For scenarios whose models differ (a payload or a mass
mismatch per scenario), one call per scenario. ABA is taken in Pinocchio's
WORLD convention, the one ``abaInParallel`` uses.

Each call is bound once to the state rows it reads (views into the packed
state, framework/layout.py) and returns its result flat, scenario n's
vector at [n nv, (n + 1) nv).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from .model import RobotModel

Call = Callable[[], np.ndarray]


class Dynamics:
    """ABA and RNEA of N scenarios, each on its own model.

    Args:
        models: One model per scenario (the same object, or equal models, share one pool).
        threads: OpenMP threads of the parallel calls.
        pooled: Whether equal models may share one pool (False: one call per scenario on its own model, whose
            parameters the caller may change between calls).
    """

    def __init__(self, models: Sequence[RobotModel], threads: int = 1, pooled: bool = True):
        self.models = [m.model for m in models]
        self.threads = max(1, int(threads))
        first = self.models[0]
        self.shared = pooled and all(m is first or m == first for m in self.models)
        self.pool = pin.ModelPool(first, self.threads) if self.shared and len(self.models) > 1 else None
        self.datas = [m.createData() for m in self.models]

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> Call:
        """A call returning ABA(q_n, v_n, τ_n) [rad/s²] for rows (N, ·) of q, v, τ."""
        return self._bind(pin.aba, pin.abaInParallel, q, v, tau, (pin.Convention.WORLD,))

    def inverse(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> Call:
        """A call returning RNEA(q_n, v_n, a_n) [N·m or N] for rows (N, ·) of q, v, a."""
        return self._bind(pin.rnea, pin.rneaInParallel, q, v, a, ())

    def _bind(self, single: Callable[..., np.ndarray], parallel: Callable[..., None], x: np.ndarray, y: np.ndarray,
              z: np.ndarray, extra: tuple) -> Call:
        n = x.shape[0]
        if n == 1:  # C-implemented partial: no Python frame per call
            return functools.partial(single, self.models[0], self.datas[0], x[0], y[0], z[0], *extra)
        out = np.empty(y.shape)
        flat = out.reshape(-1)
        if self.pool is not None:
            # (N, n) C-order rows are (n, N) Fortran-order matrices: Pinocchio's column per scenario.
            call = functools.partial(parallel, self.threads, self.pool, x.T, y.T, z.T, out.T)

            def pooled() -> np.ndarray:
                call()
                return flat
            return pooled
        # One call per scenario, each bound once to its model, data and state rows (views: they follow the state).
        calls = [(out[i], functools.partial(single, self.models[i], self.datas[i], x[i], y[i], z[i], *extra))
                 for i in range(n)]

        def per_row() -> np.ndarray:
            for row, call in calls:
                row[:] = call()
            return flat
        return per_row
