"""Chebyshev bases: the recursion, the closed form, node counts, scaling and learning."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev

from framework.exceptions import ConfigError
from framework.onn import (
    PerJointNetworks,
    ChebyshevBasis,
    OrthogonalNeuralNetwork,
    chebyshev_table,
    multi_indices,
    node_count,
    scale_to_unit,
)


def test_recursion_equals_numpy_chebyshev():
    x = np.random.default_rng(0).uniform(-1, 1, 200)
    table = chebyshev_table(x, 10)
    for i in range(11):
        coefficients = np.zeros(i + 1)
        coefficients[i] = 1.0
        np.testing.assert_allclose(table[i], chebyshev.chebval(x, coefficients), rtol=0, atol=1e-12)


def test_paper_polynomials_eq_19():
    x = np.linspace(-1, 1, 11)
    table = chebyshev_table(x, 5)
    np.testing.assert_allclose(table[2], 2 * x**2 - 1, atol=1e-12)
    np.testing.assert_allclose(table[3], 4 * x**3 - 3 * x, atol=1e-12)
    np.testing.assert_allclose(table[4], 8 * x**4 - 8 * x**2 + 1, atol=1e-12)
    np.testing.assert_allclose(table[5], 16 * x**5 - 20 * x**3 + 5 * x, atol=1e-12)


@pytest.mark.parametrize("basis", ["diagonal", "tensor", "total-degree"])
def test_basis_evaluation_equals_product_of_recursion(basis):
    rng = np.random.default_rng(1)
    m, n = 3, 4
    b = ChebyshevBasis(basis, m, n)
    for _ in range(20):
        x = rng.uniform(-1, 1, m)
        table = chebyshev_table(x, n)
        expected = np.array([np.prod([table[a[k], k] for k in range(m)]) for a in b.indices])
        np.testing.assert_allclose(b.evaluate(x), expected, rtol=0, atol=1e-12)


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
    psi = np.array([b.evaluate(p) for p in grid])
    gram = psi.T @ psi
    off_diagonal = gram - np.diag(np.diag(gram))
    assert np.max(np.abs(off_diagonal)) < 1e-9 * np.max(np.diag(gram))


def test_too_large_basis_is_refused():
    with pytest.raises(ConfigError, match="nodes"):
        ChebyshevBasis("tensor", 14, 10)


def test_scaling_maps_range_onto_unit_interval_and_clips():
    lower, upper = np.array([-2.0, 0.0]), np.array([2.0, 4.0])
    np.testing.assert_allclose(scale_to_unit(lower, lower, upper), [-1, -1])
    np.testing.assert_allclose(scale_to_unit(upper, lower, upper), [1, 1])
    np.testing.assert_allclose(scale_to_unit(np.array([0.0, 2.0]), lower, upper), [0, 0])
    np.testing.assert_allclose(scale_to_unit(np.array([1e9, -1e9]), lower, upper), [1, -1])


def test_weight_update_is_eta_s_psi_per_column():
    basis = ChebyshevBasis("diagonal", 2, 3)
    net = OrthogonalNeuralNetwork(basis, [-1, -1], [1, 1], 2, learning_rate=0.5)
    x, s, dt = np.array([0.3, -0.2]), np.array([1.0, -2.0]), 1e-3
    psi = basis.evaluate(x)
    assert np.all(net.step(x, s, dt) == 0.0)  # output before the first update
    np.testing.assert_allclose(net.weights, 0.5 * dt * np.outer(psi, s), rtol=1e-15)
    np.testing.assert_allclose(net.step(x, s, dt), psi @ (0.5 * dt * np.outer(psi, s)), rtol=1e-12)


@pytest.mark.parametrize("inputs_per_joint", [2, 3])
def test_per_joint_networks_equal_separate_single_networks(inputs_per_joint):
    """Joint j's output and update are exactly those of a lone network over joint j's inputs."""
    rng = np.random.default_rng(3)
    joints, m = 3, inputs_per_joint
    basis = ChebyshevBasis("tensor", m, 3)
    lower, upper = -np.ones(m * joints), np.ones(m * joints)
    together = PerJointNetworks(basis, lower, upper, joints, 0.7)
    alone = [OrthogonalNeuralNetwork(basis, -np.ones(m), np.ones(m), 1, 0.7) for _ in range(joints)]
    for _ in range(20):
        x, s = rng.uniform(-1.2, 1.2, m * joints), rng.normal(size=joints)
        out = together.step(x, s, 1e-2)
        expected = [net.step(x[j * m:(j + 1) * m], s[j:j + 1], 1e-2)[0] for j, net in enumerate(alone)]
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-15)
