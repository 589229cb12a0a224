"""The Chebyshev network's hidden layer, output and learning (framework/onn.py states the equations).

Per scenario n: the inputs, already scaled onto [−1, 1], are S[UNIT0 + c, n, j]
(input c of joint j). A single network has one group of m nv inputs (input
j m + c); per-joint networks have nv groups of m inputs. Node i of group g is
Ψ[g, i] = Π_c T_{α_ic}(x_gc), with T_o by the recursion T_{o+1} = 2x T_o − T_{o−1}.
"""

from __future__ import annotations

from ..layout import KF, PF, SF
from .jit import kernel

#: The values of K[NETWORK]: no network, one over every joint's inputs, one per joint.
NO_NETWORK, SINGLE, PER_JOINT = range(3)


@kernel
def nodes(S, K, n, indices, table, psi):
    """Ψ of scenario n into psi[n] (groups, nodes), through table[n] (orders, groups, inputs)."""
    m = K[KF.INPUTS, n, 0]
    tab, ps = table[n], psi[n]
    orders, groups, inputs = tab.shape[0], tab.shape[1], tab.shape[2]
    for g in range(groups):
        for c in range(inputs):
            flat = g * inputs + c  # the input's index over all joints' inputs
            x = S[SF.UNIT0 + flat % m, n, flat // m]
            tab[0, g, c] = 1.0
            if orders > 1:
                tab[1, g, c] = x
            for o in range(1, orders - 1):
                tab[o + 1, g, c] = 2.0 * x * tab[o, g, c] - tab[o - 1, g, c]
    if K[KF.TENSOR, n, 0] != 0:  # every order combination: successive outer products, no index gathers
        for g in range(groups):
            row = ps[g]
            for k in range(orders):
                row[k] = tab[k, g, 0]
            size = orders
            for c in range(1, inputs):  # node (..., a, b) at index (... a) orders + b: itertools.product's order
                for i in range(size - 1, -1, -1):  # from the back, so that row[i] is read before it is written
                    p = row[i]
                    for k in range(orders - 1, -1, -1):
                        row[i * orders + k] = p * tab[k, g, c]
                size *= orders
        return
    for g in range(groups):
        row = ps[g]
        for i in range(indices.shape[0]):
            p = tab[indices[i, 0], g, 0]
            for c in range(1, inputs):
                p = p * tab[indices[i, c], g, c]
            row[i] = p


@kernel
def output_and_learning(S, P, K, n, psi, W):
    """f_ONN (S[OUT]) from the weights before the update, then W ← (1 − dt σ) W + dt η Ψ sᵀ (eq. 22-23;
    σ = P[LEAK] / dt, the leakage, 0 in the paper).

    Single network: W[n] is (nodes, nv), f_j = Σ_i Ψ_i W[i, j]. Per-joint networks: W[n] is (nv, nodes),
    f_j = Σ_i W[j, i] Ψ[j, i]. Sums run in node order.
    """
    nv = K.shape[2]
    ps, w = psi[n], W[n]
    keep = 1.0 - P[PF.LEAK, n, 0]
    if K[KF.NETWORK, n, 0] == PER_JOINT:
        for j in range(nv):
            weights, nodes_j = w[j], ps[j]
            total = weights[0] * nodes_j[0]
            for i in range(1, weights.shape[0]):
                total = total + weights[i] * nodes_j[i]
            S[SF.OUT, n, j] = total
            s, rate = S[SF.SLIDE, n, j], P[PF.LEARNING, n, j]
            for i in range(weights.shape[0]):
                weights[i] = keep * weights[i] + rate * (s * nodes_j[i])
    else:
        single = ps[0]
        for j in range(nv):
            total = single[0] * w[0, j]
            for i in range(1, w.shape[0]):
                total = total + single[i] * w[i, j]
            S[SF.OUT, n, j] = total
        for i in range(w.shape[0]):
            p = single[i]
            row = w[i]
            for j in range(nv):
                row[j] = keep * row[j] + P[PF.LEARNING, n, j] * (p * S[SF.SLIDE, n, j])
