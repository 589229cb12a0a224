"""Chebyshev bases: the recursion, the closed form, node counts, orthogonality (output and learning:
tests/test_kernels.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev

from framework.exceptions import ConfigError
from framework.kernels import onn
from framework.layout import KF, SF, State
from framework.onn import ChebyshevBasis, multi_indices, node_count


def _nodes(basis: ChebyshevBasis, x: np.ndarray) -> np.ndarray:
    """Ψ(x) of a single network over the inputs x ∈ [−1, 1]^m, by the network's kernel."""
    m = len(x)
    state = State(1, m, m)  # one input per "joint": input j of the single network is T[UNIT0, 0, j]
    params = state.params
    state.T[SF.UNIT0, 0], params.I[KF.INPUTS, 0] = x, 1
    table, psi = np.zeros((1, basis.order + 1, 1, m)), np.zeros((1, 1, basis.size))
    onn.nodes(state.S, state.arrays[3], 0, np.ascontiguousarray(basis.indices, dtype=np.int64), table, psi)
    return psi[0, 0]


def test_paper_polynomials_eq_19():
    b = ChebyshevBasis("diagonal", 1, 5)
    for x in np.linspace(-1, 1, 11):
        np.testing.assert_allclose(_nodes(b, np.array([x])),
                                   [1, x, 2 * x**2 - 1, 4 * x**3 - 3 * x, 8 * x**4 - 8 * x**2 + 1,
                                    16 * x**5 - 20 * x**3 + 5 * x], rtol=0, atol=1e-12)


def test_recursion_equals_numpy_chebyshev():
    b = ChebyshevBasis("diagonal", 1, 10)
    for x in np.random.default_rng(0).uniform(-1, 1, 50):
        expected = [chebyshev.chebval(x, np.eye(11)[i]) for i in range(11)]
        np.testing.assert_allclose(_nodes(b, np.array([x])), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("m,n", [(1, 10), (2, 3), (4, 10), (3, 5)])
def test_node_counts(m, n):
    assert ChebyshevBasis("diagonal", m, n).size == n + 1
    if (n + 1) ** m <= 20000:
        tensor = multi_indices("tensor", m, n)
        assert len(tensor) == (n + 1) ** m == node_count("tensor", m, n)
        assert len({tuple(a) for a in tensor}) == len(tensor)  # no node twice
    total = multi_indices("total-degree", m, n)
    assert len(total) == math.comb(n + m, m) == node_count("total-degree", m, n)
    assert total.sum(axis=1).max() == n
    assert len({tuple(a) for a in total}) == len(total)


def test_tensor_basis_is_orthogonal_under_chebyshev_weight():
    # Gauss-Chebyshev quadrature with 12 nodes is exact for these products.
    nodes = np.cos((2 * np.arange(12) + 1) * np.pi / 24)
    b = ChebyshevBasis("tensor", 2, 3)
    grid = np.array([[x, y] for x in nodes for y in nodes])
    psi = np.array([_nodes(b, p) for p in grid])
    gram = psi.T @ psi
    off_diagonal = gram - np.diag(np.diag(gram))
    assert np.max(np.abs(off_diagonal)) < 1e-9 * np.max(np.diag(gram))


def test_too_large_basis_is_refused():
    with pytest.raises(ConfigError, match="nodes"):
        ChebyshevBasis("tensor", 14, 10)
