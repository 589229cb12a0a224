"""The Chebyshev network's hidden layer, output and learning (framework/onn.py states the equations).

Per scenario n: the inputs, already scaled onto [−1, 1], are S[UNIT0 + c, n, j]
(input c of joint j). A single network has one group of m nv inputs (input
j m + c); per-joint networks have nv groups of m inputs. Node i of group g is
Ψ[i, g] = Π_c T_{α_ic}(x_gc), with T_o by the recursion T_{o+1} = 2x T_o − T_{o−1}.
"""

from __future__ import annotations

from ..layout import GF, PER_JOINT, SF
from .jit import kernel


@kernel
def nodes(S, G, n, indices, table, psi):
    """Ψ of scenario n into psi[n] (nodes, groups), through table[n] (orders, groups, inputs)."""
    m = G[GF.INPUTS, n, 0]
    orders, groups, inputs = table.shape[1], table.shape[2], table.shape[3]
    for g in range(groups):
        for c in range(inputs):
            flat = g * inputs + c  # the input's index over all joints' inputs
            x = S[SF.UNIT0 + flat % m, n, flat // m]
            table[n, 0, g, c] = 1.0
            if orders > 1:
                table[n, 1, g, c] = x
            for o in range(1, orders - 1):
                table[n, o + 1, g, c] = 2.0 * x * table[n, o, g, c] - table[n, o - 1, g, c]
    for i in range(indices.shape[0]):
        for g in range(groups):
            p = table[n, indices[i, 0], g, 0]
            for c in range(1, inputs):
                p = p * table[n, indices[i, c], g, c]
            psi[n, i, g] = p


@kernel
def output_and_learning(S, G, n, psi, W):
    """f_ONN (S[OUT]) from the weights before the update, then W += dt η Ψ sᵀ (eq. 22-23).

    Single network: W[n] is (nodes, nv), f_j = Σ_i Ψ_i W[i, j]. Per-joint networks: W[n] is (nv, nodes),
    f_j = Σ_i W[j, i] Ψ[i, j]. Sums run in node order.
    """
    nv, rate = G.shape[2], S[SF.LEARNING, n, 0]
    if G[GF.NETWORK, n, 0] == PER_JOINT:
        for j in range(nv):
            total = W[n, j, 0] * psi[n, 0, j]
            for i in range(1, W.shape[2]):
                total = total + W[n, j, i] * psi[n, i, j]
            S[SF.OUT, n, j] = total
            s = S[SF.SLIDE, n, j]
            for i in range(W.shape[2]):
                W[n, j, i] = W[n, j, i] + rate * (s * psi[n, i, j])
    else:
        for j in range(nv):
            total = psi[n, 0, 0] * W[n, 0, j]
            for i in range(1, W.shape[1]):
                total = total + psi[n, i, 0] * W[n, i, j]
            S[SF.OUT, n, j] = total
        for i in range(W.shape[1]):
            p = psi[n, i, 0]
            for j in range(nv):
                W[n, i, j] = W[n, i, j] + rate * (p * S[SF.SLIDE, n, j])
