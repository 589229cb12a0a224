"""The position sensor's sample (framework/sensor.py states the model).

Sample i, at t = i · control period, of the true q into S[SAMPLE]: the joint
coordinates θ = q ⊖ neutral quantised, Δ · rint(θ / Δ), plus noise σ · w
(w from the scenario's pre-drawn standard-normal block), back to a
configuration (neutral ⊕ θ), delayed through a ring of the last samples
(the first sample repeated until it fills), then stuck (the reading frozen
when the fault begins) or spiked once (⊕ spike).
"""

from __future__ import annotations

import numpy as np

from ..layout import GF, KF, PF, SF
from .jit import kernel
from .lie import difference, integrate

#: The sensor's fields (framework/layout.py): the sample taken and a stuck reading's frozen value; resolution,
#: noise and spike per joint, the fault times; its settings and its fault state.
FLOAT_FIELDS = (("state", "SAMPLE FROZEN"),
                ("parameter", "RESOLUTION NOISE SPIKE STUCK_START STUCK_END SPIKE_TIME"))
INTEGER_FIELDS = (("parameter", "SHAPED HAS_NOISE DELAY HAS_STUCK HAS_SPIKE"),
                  ("state", "FROZEN_VALID SPIKE_DONE FAULTY"))


@kernel
def sample(S, G, P, K, readings, noise, i, row):
    """Sample i of every live scenario; noise[n, row] holds its draws (readings: (N, ring, nq))."""
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        delay = K[KF.DELAY, n, 0]
        t = i * P[PF.CONTROL_PERIOD, n, 0]
        slot = i % (delay + 1)
        if K[KF.SHAPED, n, 0] != 0:
            noisy = K[KF.HAS_NOISE, n, 0] != 0
            for j in range(G.shape[2]):
                theta = difference(K, n, j, P[PF.NEUTRAL, n], S[SF.Q, n])
                step = P[PF.RESOLUTION, n, j]
                if step > 0:
                    theta = np.rint(theta / step) * step
                if noisy:
                    theta = theta + P[PF.NOISE, n, j] * noise[n, row, j]
                integrate(K, n, j, P[PF.NEUTRAL, n], theta, readings[n, slot])
        else:
            for c in range(S.shape[2]):
                readings[n, slot, c] = S[SF.Q, n, c]
        oldest = readings[n, max(0, i - delay) % (delay + 1)]
        if K[KF.HAS_STUCK, n, 0] != 0 and P[PF.STUCK_START, n, 0] <= t < P[PF.STUCK_END, n, 0]:
            if G[GF.FROZEN_VALID, n, 0] == 0:
                for c in range(S.shape[2]):
                    S[SF.FROZEN, n, c] = oldest[c]
                G[GF.FROZEN_VALID, n, 0] = 1
            G[GF.FAULTY, n, 0] += 1
            for c in range(S.shape[2]):
                S[SF.SAMPLE, n, c] = S[SF.FROZEN, n, c]
            continue
        G[GF.FROZEN_VALID, n, 0] = 0
        if K[KF.HAS_SPIKE, n, 0] != 0 and G[GF.SPIKE_DONE, n, 0] == 0 and t >= P[PF.SPIKE_TIME, n, 0]:
            G[GF.SPIKE_DONE, n, 0] = 1
            G[GF.FAULTY, n, 0] += 1
            for c in range(S.shape[2]):
                S[SF.SAMPLE, n, c] = oldest[c]
            for j in range(G.shape[2]):
                integrate(K, n, j, oldest, P[PF.SPIKE, n, j], S[SF.SAMPLE, n])
            continue
        for c in range(S.shape[2]):
            S[SF.SAMPLE, n, c] = oldest[c]
