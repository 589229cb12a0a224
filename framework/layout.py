"""The closed loop's state, declared once: named fields in two packed arrays with a leading scenario axis.

Everything a tick reads and writes lives in two arrays, in the spirit of
MuJoCo's ``mjData``; a kernel takes them and little else:

* ``S``, float, (fields, N, nq): one row of nq entries per field and
  scenario. Configuration fields (y, x̂1, q, ...) use all nq entries,
  tangent fields (q̇, τ, gains, ...) the first nv, scalar fields (time
  steps, fault times, ...) the first;
* ``G``, int64, (fields, N, nv): per degree of freedom integers (the joint
  layout, saturation counts) and, in their first entry, per scenario
  integers and flags (kinds, counts, ALIVE).

Field-major order makes ``S[Q]`` an (N, nq) C-contiguous matrix, which is
the column-per-scenario matrix ``pin.abaInParallel`` reads, and ``S[Q, 0]``
the vector ``pin.aba`` reads for N = 1. A single run is N = 1.

The fields are listed below by name, each group's in one string; their
indices are generated (:func:`fields`) as attributes of a named tuple, which
numba reads as compile-time constants (``S[SF.Q, n, i]``). Python code reads
the same rows through the views of :class:`State` (``state.T[SF.V, n]`` is
scenario n's q̇, nv wide).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np


def fields(group: str, names: str) -> Any:
    """A named tuple whose attributes are the indices 0, 1, ... of the whitespace-separated ``names``."""
    listed = names.split()
    return namedtuple(group, listed)(*range(len(listed)))


#: The float fields: configurations (nq wide), tangent vectors (nv wide), scalars (1 wide).
SF = fields("Float", " ".join((
    # configurations: the sample y_k the observer and controller read, the observer's x̂1, the plant's q,
    # the RK4 stage's q, the next sample y_k+1, a stuck sensor's frozen reading, the neutral configuration
    "Y X1 Q QS SAMPLE FROZEN NEUTRAL",
    "XM1 XF1",  # the TOSM observer's own x̂1 and its model-free twin's, when the twin runs
    # tangent vectors
    "X2 Z X3",                      # observer: velocity estimate, uncertainty estimate ẑ, Levant's q̈ estimate
    "XM2 ZM XF2 XF3",               # the TOSM observer's own x̂2, ẑ and its model-free twin's x̂2, q̈ estimate
    "V VS TE A1 A2 A3 V2 V3 V4",    # plant: q̇, stage q̇, stage τ − d, RK4 stage accelerations and velocities
    "TAU ACMD OUT SLIDE TRACKING",  # controller: τ, a_ref (+ f), f_ONN, s = ė + Γ e, logged q_d ⊖ q
    "DAMPING FRICTION TAU_NET",     # the model's joint damping b and friction F; τ − b x̂2 − F tanh(x̂2 / ε)
    "UNIT0 UNIT1 UNIT2",            # ONN inputs of each joint, scaled onto [-1, 1]
    "SUM0 SUM1 SUM2 SPAN0 SPAN1 SPAN2",  # ONN input ranges: a + b and b - a per input
    "KP KD GAMMA LIMIT",            # controller gains and the torque limit
    "K1 K2 K3 KF1 KF2 KF3",         # observer gains, in a row: its own and the model-free twin's
    # gain adaptation, in rows: ρ (L = ρ L₀), its bounds and ρ when |e1| last rose past the accuracy, for the
    # observer and for its twin; the sensor's accuracy
    "GAIN_SCALE SCALE_MIN SCALE_MAX SCALE_BASE GAIN_SCALE_F SCALE_MIN_F SCALE_MAX_F SCALE_BASE_F ACCURACY",
    "RESOLUTION NOISE SPIKE",       # sensor
    "QUADRATIC SINE_AMPLITUDE SINE_FREQUENCY VISCOUS COULOMB LOAD_AMPLITUDE LOAD_PHASE DRY",  # uncertainty
    # scalars
    "PLANT_STEP CONTROL_PERIOD OBSERVER_STEP LEARNING FD_ALPHA SMOOTHING LOAD_FREQUENCY MODEL_SMOOTHING",
    "STICTION_BAND",
    "ADAPT_UP ADAPT_DOWN ADAPT_EPISODE",  # observer gain adaptation: growth and decay rates, growth per excursion
    "LEAK",                               # ONN: dt σ, the weights' leakage per tick
    "STUCK_START STUCK_END SPIKE_TIME",
)))

#: The integer fields: per degree of freedom (nv wide), then per scenario (1 wide).
GF = fields("Integer", " ".join((
    "IQ CIRCLE SATURATED",  # each degree of freedom's first configuration column, continuous or not, saturated ticks
    "MODEL_FREE",           # the joint's estimate is the model-free twin's
    "ALIVE",                                   # 0 once the scenario diverged: the kernels leave it alone
    "NETWORK INPUTS ACCELERATION_OUTPUT SUBTRACT_Z TENSOR",  # controller: network kind, inputs per joint, flags
    "JOINT_FRICTION",                          # the model states joint damping or friction (DAMPING, FRICTION)
    "OBSERVER OBSERVER_SUBSTEPS DISCRETISATION",  # observer kind, internal steps, euler/taylor/semi-implicit
    "ADAPTIVE TWIN TWIN_READY",     # observer: adapted gains, a model-free twin, the twin started
    "HAS_QUADRATIC HAS_SINE HAS_FRICTION HAS_LOAD HAS_DRY",   # uncertainty terms present
    "SHAPED HAS_NOISE DELAY HAS_STUCK HAS_SPIKE FROZEN_VALID SPIKE_DONE FAULTY",  # sensor settings and state
)))

# Values of the kind fields.
NO_NETWORK, SINGLE, PER_JOINT = range(3)  # G[NETWORK]
TOSM, SOSM, LEVANT, FINITE_DIFFERENCE, TRUE_VELOCITY = range(5)  # G[OBSERVER]
EULER, TAYLOR, SEMI_IMPLICIT = range(3)  # G[DISCRETISATION]
DISCRETISATION_NAMES = ("euler", "taylor", "semi-implicit")

# Rows of the log block L, (7, ticks, N, nq), in SimulationLog's order; tangent series in the first nv columns.
LOG_Q, LOG_V, LOG_Y, LOG_X2, LOG_Z, LOG_TAU, LOG_E = range(7)


class State:
    """The two arrays of N scenarios of one joint layout (nq, nv), zero-filled; ALIVE set.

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
        self.I[GF.ALIVE] = 1

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(S, G), in the order the kernels take them."""
        return self.S, self.G
