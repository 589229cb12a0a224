"""The model interface against the paper's closed form and against itself."""

from __future__ import annotations

import numpy as np
import pytest

from framework.exceptions import ModelError
from framework.model import RobotModel

L1 = L2 = 1.0
M1 = M2 = 1.0
G = 9.81


def paper_mass_matrix(q):
    c2 = np.cos(q[1])
    m11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    m12 = M2 * L2**2 + M2 * L1 * L2 * c2
    return np.array([[m11, m12], [m12, M2 * L2**2]])


def paper_coriolis_vector(q, v):
    s2 = np.sin(q[1])
    return np.array([-M2 * L1 * L2 * (2 * v[0] * v[1] + v[1] ** 2) * s2, M2 * L1 * L2 * v[0] ** 2 * s2])


def paper_gravity(q):
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(M1 + M2) * G * L1 * c1 + M2 * G * L2 * c12, M2 * G * L2 * c12])


def test_pinocchio_equals_paper_closed_form_at_100_states(paper_model):
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-5, 5, 2)
        np.testing.assert_allclose(paper_model.mass_matrix(q), paper_mass_matrix(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(paper_model.coriolis_matrix(q, v) @ v, paper_coriolis_vector(q, v),
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(paper_model.gravity(q), paper_gravity(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(paper_model.nonlinear_effects(q, v),
                                   paper_coriolis_vector(q, v) + paper_gravity(q), rtol=0, atol=1e-9)


def _states(model: RobotModel, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield model.random_configuration(rng), rng.uniform(-3, 3, model.nv), rng.uniform(-10, 10, model.nv)


def test_aba_inverts_rnea(paper_model):
    for q, v, a in _states(paper_model, 50, 1):
        tau = paper_model.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(paper_model.forward_dynamics(q, v, tau), a, rtol=0, atol=1e-9)


def test_mass_matrix_inverse_matches_aba_columns(paper_model):
    for q, _, _ in _states(paper_model, 50, 2):
        # ABA with zero velocity and gravity removed gives M⁻¹ τ column by column.
        g = paper_model.gravity(q)
        columns = np.column_stack([paper_model.forward_dynamics(q, np.zeros(2), g + e) for e in np.eye(2)])
        np.testing.assert_allclose(paper_model.mass_matrix_inverse(q), columns, rtol=0, atol=1e-9)
        np.testing.assert_allclose(paper_model.mass_matrix_inverse(q) @ paper_model.mass_matrix(q),
                                   np.eye(2), rtol=0, atol=1e-9)


def test_mass_matrix_derivative_minus_twice_coriolis_is_skew(paper_model):
    # Ṁ by central differences of CRBA along v (positions moved with integrate): error O(h²).
    h = 1e-6
    for q, v, _ in _states(paper_model, 50, 3):
        m_plus = paper_model.mass_matrix(paper_model.integrate(q, h * v))
        m_minus = paper_model.mass_matrix(paper_model.integrate(q, -h * v))
        m_dot = (m_plus - m_minus) / (2 * h)
        n = m_dot - 2 * paper_model.coriolis_matrix(q, v)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-6)


def test_missing_urdf_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        RobotModel.from_urdf(tmp_path / "nope.urdf")


@pytest.mark.parametrize("continuous", [False, True])
def test_configurations_of_many_rows_equal_one_at_a_time(tmp_path, continuous):
    """configurations (one array operation where nq = nv) gives configuration's numbers, bit for bit,
    on revolute joints and on a continuous one (q = (cos θ1, sin θ1, θ2))."""
    from pathlib import Path

    urdf = (Path(__file__).parents[1] / "urdf" / "paper_2dof.urdf").read_text()
    if continuous:
        urdf = urdf.replace('type="revolute"', 'type="continuous"', 1)
    (tmp_path / "arm.urdf").write_text(urdf)
    model = RobotModel.from_urdf(tmp_path / "arm.urdf")
    assert model.nq == (3 if continuous else 2)
    theta = np.random.default_rng(3).uniform(-4.0, 4.0, (50, 2))
    theta[0] = -0.0
    rows = model.configurations(theta)
    assert rows.shape == (50, model.nq)
    assert np.array_equal(rows, np.array([model.configuration(t) for t in theta]))
