"""Each block's kernel against its equations: closed forms, independent NumPy statements, convergence orders."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from framework.kernels import controllers, lie, observers, onn, rk4, sensor
from framework.kernels.observers import EULER, FINITE_DIFFERENCE, LEVANT, TAYLOR, TOSM
from framework.kernels.onn import PER_JOINT, SINGLE
from framework.layout import GF, KF, PF, SF
from framework.onn import ChebyshevBasis
from framework.uncertainty import (
    LoadDisturbance,
    PositionQuadraticFriction,
    Uncertainty,
    VelocitySineDisturbance,
    ViscousCoulombFriction,
)

from .utils import state_for

# -- lie: ⊕ and ⊖ ------------------------------------------------------------------

def test_so2_integrate_and_difference_equal_pinocchio_bit_for_bit():
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "continuous")
    rng = np.random.default_rng(1)
    angles = np.concatenate([rng.uniform(-np.pi, np.pi, 400), rng.uniform(-1e-3, 1e-3, 100)])
    steps = np.concatenate([rng.uniform(-4.0, 4.0, 300), rng.uniform(-1e-4, 1e-4, 100),
                            np.pi + rng.uniform(-1e-6, 1e-6, 100)])
    for angle, step in zip(angles, steps):
        start = np.array([np.cos(angle), np.sin(angle)])
        moved = pin.integrate(model, start, np.array([step]))
        assert np.array_equal(lie.so2_integrate(start[0], start[1], step), moved)
        assert lie.so2_difference(start[0], start[1], moved[0], moved[1]) == pin.difference(model, start, moved)[0]


# -- uncertainty ---------------------------------------------------------------------

def test_each_uncertainty_term_equals_its_formula(paper_model):
    rng = np.random.default_rng(2)
    terms = Uncertainty([PositionQuadraticFriction([1.2, 3.2]), VelocitySineDisturbance([0.25, 3.0], [2.0, 2.0]),
                         ViscousCoulombFriction([0.4, 0.2], [1.0, 0.5], 0.01),
                         LoadDisturbance([0.7, 0.3], 1.5, [0.0, 1.0])], 2)
    t, q, v = rng.uniform(0, 10, 50), rng.uniform(-2, 2, (50, 2)), rng.uniform(-3, 3, (50, 2))
    expected = (np.array([1.2, 3.2]) * q * q + np.array([0.25, 3.0]) * np.sin(2.0 * v)
                + np.array([0.4, 0.2]) * v + np.array([1.0, 0.5]) * np.tanh(v / 0.01)
                + np.array([0.7, 0.3]) * np.sin(1.5 * t[:, None] + np.array([0.0, 1.0])))
    np.testing.assert_allclose(terms.torque(t, q, v), expected, rtol=1e-13, atol=1e-13)


# -- plant: RK4 ----------------------------------------------------------------------

def _rk4_kernel(model, q, v, tau, h, steps):
    """``steps`` RK4 steps of the plant's kernels, with pin.aba between them, as the loop calls them."""
    state = state_for(model)
    params = state.params
    C, T = state.C, state.T
    C[SF.Q, 0], T[SF.V, 0], T[SF.TAU, 0], params.P[PF.PLANT_STEP, 0] = q, v, tau, h
    data = model.model.createData()

    def aba():
        return pin.aba(model.model, data, C[SF.QS, 0], T[SF.VS, 0], T[SF.TE, 0], pin.Convention.WORLD)

    rk4.rk4_begin(*state.arrays, 0.0)
    for _ in range(steps):
        for stage in range(3):
            rk4.rk4_stage(*state.arrays, aba(), stage, 0.0)
        rk4.rk4_last_stage(*state.arrays, aba(), 0.0)
    return C[SF.Q, 0].copy(), T[SF.V, 0].copy()


def _rk4_numpy(model, q, v, tau, h, steps):
    """The same method stated independently in NumPy."""
    f = model.forward_dynamics
    for _ in range(steps):
        a1 = f(q, v, tau)
        a2 = f(q + h / 2 * v, v + h / 2 * a1, tau)
        a3 = f(q + h / 2 * (v + h / 2 * a1), v + h / 2 * a2, tau)
        a4 = f(q + h * (v + h / 2 * a2), v + h * a3, tau)
        q = q + h / 6 * (v + 2 * (v + h / 2 * a1 + v + h / 2 * a2) + v + h * a3)
        v = v + h / 6 * (a1 + 2 * (a2 + a3) + a4)
    return q, v


def test_rk4_kernel_equals_a_numpy_rk4_and_has_order_four(paper_model):
    q0, v0, tau = np.array([-0.5, 0.8]), np.array([0.3, -0.2]), np.array([1.0, 0.5])
    ours = _rk4_kernel(paper_model, q0, v0, tau, 1e-3, 100)
    theirs = _rk4_numpy(paper_model, q0, v0, tau, 1e-3, 100)
    np.testing.assert_allclose(ours[0], theirs[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours[1], theirs[1], rtol=0, atol=1e-12)
    reference = _rk4_kernel(paper_model, q0, v0, tau, 1e-4, 2000)[0]
    errors = [np.max(np.abs(_rk4_kernel(paper_model, q0, v0, tau, h, int(round(0.2 / h)))[0] - reference))
              for h in (0.02, 0.01)]
    assert 3.6 <= np.log2(errors[0] / errors[1]) <= 4.4, errors  # order 4


# -- observers -----------------------------------------------------------------------

@pytest.mark.parametrize("square_root", [True, False])
def test_implicit_error_solves_its_equation(square_root):
    alpha = 0.5 if square_root else 2 / 3
    rng = np.random.default_rng(3)
    for r, c in zip(rng.normal(scale=1e-2, size=300), rng.uniform(0, 50, 300)):
        e = observers.implicit_error(r, c, square_root)
        assert abs(e + c * abs(e) ** alpha * np.sign(e) - r) <= 1e-12 * max(1.0, abs(r)), (r, c, e)
        assert np.sign(e) == np.sign(r) and abs(e) <= abs(r)


def _one_observer_step(model, kind, scheme, y, x1, x2, z, f, k, h):
    state = state_for(model)
    params = state.params
    C, T = state.C, state.T
    C[SF.Y, 0], C[SF.X1, 0], T[SF.X2, 0], T[SF.Z, 0] = y, x1, x2, z
    params.T[PF.K1, 0], params.T[PF.K2, 0], params.T[PF.K3, 0] = k
    params.I[KF.OBSERVER, 0], params.I[KF.DISCRETISATION, 0], params.P[PF.OBSERVER_STEP, 0] = kind, scheme, h
    params.I[KF.INTERNAL_STEPS, 0] = 1
    observers.sliding_mode_step(*state.arrays, f)
    return C[SF.X1, 0].copy(), T[SF.X2, 0].copy(), T[SF.Z, 0].copy()


@pytest.mark.parametrize("scheme", [EULER, TAYLOR])
def test_tosm_step_equals_its_equations(paper_model, scheme):
    rng = np.random.default_rng(4)
    k, h = (np.array([3.0, 4.0]), np.array([20.0, 30.0]), np.array([50.0, 60.0])), 1e-3
    for _ in range(50):
        y, x1, x2, z, f = rng.normal(size=(5, 2))
        e = y - x1
        s, root = np.sign(e), np.cbrt(np.abs(e))
        u1, u2, u3 = k[0] * root ** 2 * s, k[1] * root * s, k[2] * s
        rate = f + z + u2
        x1_new = x1 + h * (x2 + u1) + (0.5 * h * h * rate if scheme == 1 else 0.0)
        x2_new = x2 + h * rate + (0.5 * h * h * u3 if scheme == 1 else 0.0)
        ours = _one_observer_step(paper_model, TOSM, scheme, y, x1, x2, z, f, k, h)
        np.testing.assert_allclose(ours[0], x1_new, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(ours[1], x2_new, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(ours[2], z + h * u3, rtol=1e-14, atol=1e-14)


def test_levant_differentiator_is_exact_on_a_cubic_after_convergence(paper_model):
    """q = t³ has q⃛ = 6 ≤ L: after its finite-time convergence the differentiator's velocity error is
    of the sampling's order (Levant's O(h²) for the Taylor step), without any model."""
    L, h = 20.0, 1e-4
    k = (np.full(2, 2 * L ** (1 / 3)), np.full(2, 2.12 * L ** (2 / 3)), np.full(2, 1.1 * L))
    state = state_for(paper_model)
    params = state.params
    C, T = state.C, state.T
    params.T[PF.K1, 0], params.T[PF.K2, 0], params.T[PF.K3, 0] = k
    params.I[KF.OBSERVER, 0], params.I[KF.DISCRETISATION, 0], params.P[PF.OBSERVER_STEP, 0] = LEVANT, TAYLOR, h
    params.I[KF.INTERNAL_STEPS, 0] = 1
    zero = np.zeros(2)
    for step in range(int(round(3.0 / h))):
        t = step * h
        C[SF.Y, 0] = [t ** 3, 0.5 * t ** 3]
        observers.sliding_mode_step(*state.arrays, zero)
    t = 3.0
    np.testing.assert_allclose(T[SF.X2, 0], [3 * t ** 2, 1.5 * t ** 2], rtol=0, atol=2e-3)
    np.testing.assert_allclose(T[SF.X3, 0], [6 * t, 3 * t], rtol=0, atol=0.1)
    assert np.all(T[SF.Z, 0] == 0.0)  # the model-free observer leaves the uncertainty estimate alone


def test_finite_difference_step_equals_its_equations(paper_model):
    state = state_for(paper_model)
    params = state.params
    C, T = state.C, state.T
    params.I[KF.OBSERVER, 0], params.P[PF.CONTROL_PERIOD, 0], params.P[PF.FD_ALPHA, 0] = FINITE_DIFFERENCE, 1e-3, 0.25
    C[SF.X1, 0], C[SF.SAMPLE, 0], T[SF.X2, 0] = [0.1, 0.2], [0.1005, 0.1990], [0.3, -0.1]
    observers.sampled_step(*state.arrays)
    raw = (np.array([0.1005, 0.1990]) - [0.1, 0.2]) / 1e-3
    np.testing.assert_allclose(T[SF.X2, 0], np.array([0.3, -0.1]) + 0.25 * (raw - [0.3, -0.1]), rtol=1e-14)
    assert np.array_equal(C[SF.X1, 0], [0.1005, 0.1990])


# -- ONN -----------------------------------------------------------------------------

@pytest.mark.parametrize("leakage", [0.0, 5.0])
@pytest.mark.parametrize("basis,structure", [("diagonal", SINGLE), ("total-degree", SINGLE), ("tensor", PER_JOINT)])
def test_network_nodes_output_and_learning_equal_their_closed_forms(basis, structure, leakage):
    """Ψ, f = WᵀΨ and one Euler step of W' = η s Ψ − σ W (dt = 1 ms, η = 0.5, σ = 0 or 5 /s)."""
    rng = np.random.default_rng(5)
    nv, m, order = 2, 2, 4
    single = structure == SINGLE
    b = ChebyshevBasis(basis, m * nv if single else m, order)
    state = state_for_size(nv)
    params = state.params
    T = state.T
    params.I[KF.INPUTS, 0], params.I[KF.NETWORK, 0], params.T[PF.LEARNING, 0] = m, structure, 1e-3 * 0.5
    params.P[PF.LEAK, 0] = 1e-3 * leakage
    keep = 1.0 - 1e-3 * leakage
    x = rng.uniform(-1, 1, (nv, m))
    T[SF.UNIT0, 0], T[SF.UNIT1, 0] = x[:, 0], x[:, 1]
    T[SF.SLIDE, 0] = s = rng.normal(size=nv)
    groups, inputs = (1, m * nv) if single else (nv, m)
    table = np.zeros((1, order + 1, groups, inputs))
    psi = np.zeros((1, groups, b.size))
    W0 = rng.normal(size=(b.size, nv) if single else (nv, b.size))
    W = W0[None].copy()
    indices = np.ascontiguousarray(b.indices, dtype=np.int64)
    onn.nodes(state.S, state.arrays[3], 0, indices, table, psi)
    onn.output_and_learning(state.S, *state.arrays[2:], 0, psi, W)
    closed = np.cos(np.arange(order + 1)[:, None, None] * np.arccos(x.reshape(groups, inputs))[None])  # T_i(x)
    expected_psi = np.array([[np.prod([closed[a[c], g, c] for c in range(inputs)]) for g in range(groups)]
                             for a in b.indices])
    np.testing.assert_allclose(psi[0], expected_psi.T, rtol=0, atol=1e-12)
    if single:
        np.testing.assert_allclose(T[SF.OUT, 0], expected_psi[:, 0] @ W0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(W[0], keep * W0 + 5e-4 * np.outer(expected_psi[:, 0], s), rtol=0, atol=1e-14)
    else:
        np.testing.assert_allclose(T[SF.OUT, 0], np.sum(W0 * expected_psi.T, axis=1), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(W[0], keep * W0 + 5e-4 * s[:, None] * expected_psi.T, rtol=0, atol=1e-14)


def state_for_size(nv: int):
    from framework.layout import State

    return State(1, nv, nv)


# -- controllers ---------------------------------------------------------------------

def test_controller_front_and_torque_equal_the_ctc_law_with_saturation(paper_model):
    rng = np.random.default_rng(6)
    state = state_for(paper_model)
    params = state.params
    C, T, J = state.C, state.T, state.J
    y, x2, qd, vd, ad = rng.normal(size=(5, 2))
    C[SF.Y, 0], C[SF.Q, 0], T[SF.X2, 0] = y, y, x2
    gains = params.T
    gains[PF.KP, 0], gains[PF.KD, 0] = [20.0, 30.0], [100.0, 90.0]
    gains[PF.GAMMA, 0], gains[PF.LIMIT, 0] = [5.0, 5.0], [1.0, 1e9]
    R = np.array([[qd, vd, ad]])
    dummy = np.zeros((1, 1, 1))
    controllers.front(*state.arrays, R, 0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 1, 1)), dummy, dummy)
    e, ed = qd - y, vd - x2
    np.testing.assert_allclose(T[SF.ACMD, 0], ad + np.array([100.0, 90.0]) * ed + np.array([20.0, 30.0]) * e,
                               rtol=1e-14)
    np.testing.assert_allclose(T[SF.SLIDE, 0], ed + 5.0 * e, rtol=1e-14)
    rnea = np.array([-3.0, 2.0])
    controllers.torque(*state.arrays, rnea)
    assert np.array_equal(T[SF.TAU, 0], [-1.0, 2.0]) and np.array_equal(J[GF.SATURATED, 0], [1, 0])


def test_network_inputs_far_outside_their_range_are_clipped(paper_model):
    state = state_for(paper_model)
    params = state.params
    T = state.T
    ranges = params.T
    ranges[PF.SUM0, 0], ranges[PF.SUM1, 0], ranges[PF.SPAN0, 0], ranges[PF.SPAN1, 0] = 0.0, 0.0, 2.0, 2.0  # [-1, 1]
    params.I[KF.INPUTS, 0] = 2
    R = np.array([[[1e6, -1e6], [1e6, -1e6], [0.0, 0.0]]])
    dummy = np.zeros((1, 1, 1))
    controllers.front(*state.arrays, R, 0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 1, 1)), dummy, dummy)
    assert np.array_equal(T[SF.UNIT0, 0], [1.0, -1.0]) and np.array_equal(T[SF.UNIT1, 0], [1.0, -1.0])


# -- sensor --------------------------------------------------------------------------

def _sensor(model, delay=0, resolution=0.0, noise=0.0):
    state = state_for(model)
    params = state.params
    params.T[PF.RESOLUTION, 0], params.T[PF.NOISE, 0] = resolution, noise
    params.I[KF.DELAY, 0], params.P[PF.CONTROL_PERIOD, 0] = delay, 1.0
    params.I[KF.SHAPED, 0], params.I[KF.HAS_NOISE, 0] = resolution > 0 or noise > 0, noise > 0
    return state, np.zeros((1, delay + 1, model.nq))


def test_quantisation_gives_the_nearest_multiple_of_the_step(paper_model):
    step = 2 * np.pi / 2 ** 16
    state, readings = _sensor(paper_model, resolution=step)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-3, 3, (200, 2)):
        state.C[SF.Q, 0] = q
        sensor.sample(*state.arrays, readings, np.zeros((1, 1, 2)), 0, 0)
        np.testing.assert_array_equal(state.C[SF.SAMPLE, 0], np.rint(q / step) * step)


def test_delay_returns_the_sample_taken_d_ticks_before(paper_model):
    state, readings = _sensor(paper_model, delay=3)
    out = []
    for i in range(10):
        state.C[SF.Q, 0] = [float(i), 0.0]
        sensor.sample(*state.arrays, readings, np.zeros((1, 1, 2)), i, 0)
        out.append(state.C[SF.SAMPLE, 0, 0])
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_noise_adds_sigma_times_the_draw(paper_model):
    state, readings = _sensor(paper_model, noise=1e-3)
    draws = np.random.default_rng(8).standard_normal((1, 1, 2))
    state.C[SF.Q, 0] = [0.5, -0.25]
    sensor.sample(*state.arrays, readings, draws, 0, 0)
    np.testing.assert_allclose(state.C[SF.SAMPLE, 0], [0.5, -0.25] + 1e-3 * draws[0, 0], rtol=0, atol=1e-16)


def test_stuck_and_spike_faults(paper_model):
    state, readings = _sensor(paper_model)
    params = state.params
    I = state.I
    params.I[KF.HAS_STUCK, 0], params.P[PF.STUCK_START, 0], params.P[PF.STUCK_END, 0] = 1, 2.0, 4.0
    params.I[KF.HAS_SPIKE, 0], params.P[PF.SPIKE_TIME, 0], params.T[PF.SPIKE, 0] = 1, 6.0, [0.1, -0.2]
    out = []
    for i in range(8):
        state.C[SF.Q, 0] = [float(i), 0.0]
        sensor.sample(*state.arrays, readings, np.zeros((1, 1, 2)), i, 0)
        out.append(state.C[SF.SAMPLE, 0].tolist())
    assert [o[0] for o in out] == [0.0, 1.0, 2.0, 2.0, 4.0, 5.0, 6.1, 7.0]  # frozen over [2, 4) s, spiked at 6 s
    assert out[6][1] == -0.2 and I[GF.FAULTY, 0] == 3


def test_the_described_dissipation_is_compensated_at_the_reference_velocity_never_at_the_estimate(paper_model):
    """c = b q̇_r + F tanh(q̇_r / ε), q̇_r = θ q̇_d + λ (q_d ⊖ y), is added to RNEA's torque and taken out of what
    the observer's ABA sees (TAU_NET); another velocity estimate leaves it as it is, to the bit."""
    rng = np.random.default_rng(11)
    state = state_for(paper_model)
    params = state.params
    C, T = state.C, state.T
    y, qd, vd, ad = rng.normal(size=(4, 2))
    C[SF.Y, 0], T[SF.X2, 0], params.T[PF.LIMIT, 0] = y, [0.3, -0.02], 1e9
    params.T[PF.KP, 0], params.T[PF.KD, 0] = 225.0, 30.0
    b, F, lam, eps, share = [2.0, 0.5], [1.0, 0.8], [15.0, 4.0], [0.01, 0.2], [1.0, 0.6]
    params.T[PF.DAMPING, 0], params.T[PF.FRICTION, 0], params.T[PF.DISSIPATION_GAIN, 0] = b, F, lam
    params.T[PF.FRICTION_SMOOTHING, 0], params.T[PF.DISSIPATION_SHARE, 0] = eps, share
    params.I[KF.JOINT_FRICTION, 0] = 1
    R = np.array([[qd, vd, ad]])
    dummy = np.zeros((1, 1, 1))
    rnea = np.array([1.5, -0.7])

    def compensated():
        controllers.front(*state.arrays, R, 0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 1, 1)), dummy, dummy)
        controllers.torque(*state.arrays, rnea)
        return T[SF.TAU, 0].copy(), T[SF.TAU_NET, 0].copy()

    tau, net = compensated()
    reference = np.array(share) * vd + np.array(lam) * (qd - y)
    c = np.array(b) * reference + np.array(F) * np.tanh(reference / np.array(eps))
    np.testing.assert_allclose(tau, rnea + c, rtol=1e-14)
    np.testing.assert_allclose(net, rnea, rtol=1e-14)
    T[SF.X2, 0] = [-40.0, 12.0]  # a wild estimate: the compensation does not see it
    assert np.array_equal(compensated()[0], tau)
    params.I[KF.JOINT_FRICTION, 0] = 0  # a URDF that states none: RNEA's torque, unchanged
    tau, net = compensated()
    assert np.array_equal(tau, rnea) and np.array_equal(net, rnea)


@pytest.mark.parametrize("inputs,order", [(2, 3), (3, 3), (3, 1), (1, 4)])
def test_the_tensor_basis_fast_path_equals_the_gather_bit_for_bit(inputs, order):
    """Successive outer products in input order give each node's product exactly as the index gather does."""
    nv = 3
    b = ChebyshevBasis("tensor", inputs, order)
    results = []
    for tensor in (0, 1):
        state = state_for_size(nv)
        params = state.params
        params.I[KF.INPUTS, 0], params.I[KF.NETWORK, 0], params.I[KF.TENSOR, 0] = inputs, PER_JOINT, tensor
        x = np.random.default_rng(11).uniform(-1, 1, (nv, inputs))
        for c in range(inputs):
            state.T[SF.UNIT0 + c, 0] = x[:, c]
        table, psi = np.zeros((1, order + 1, nv, inputs)), np.zeros((1, nv, b.size))
        onn.nodes(state.S, state.arrays[3], 0, np.ascontiguousarray(b.indices, dtype=np.int64), table, psi)
        results.append(psi.copy())
    assert np.array_equal(results[0], results[1]) and np.all(results[0][0, :, 0] == 1.0)  # T_0 ⋯ T_0 = 1


@pytest.mark.parametrize("structure,basis", [(SINGLE, "diagonal"), (PER_JOINT, "tensor")])
def test_weights_stay_bounded_with_inputs_a_million_times_their_range(structure, basis):
    """Clipped inputs give |Ψ_i| ≤ 1, so each update moves a weight by at most dt η |s|."""
    rng = np.random.default_rng(9)
    nv, m, order = 2, 2, 3
    b = ChebyshevBasis(basis, m * nv if structure == SINGLE else m, order)
    state = state_for_size(nv)
    params = state.params
    T = state.T
    params.I[KF.INPUTS, 0], params.I[KF.NETWORK, 0], params.I[KF.TENSOR, 0] = m, structure, basis == "tensor"
    params.T[PF.SPAN0, 0], params.T[PF.SPAN1, 0], params.T[PF.LEARNING, 0] = 2.0, 2.0, 1e-3 * 0.5  # inputs from [-1, 1]
    groups, inputs = (1, m * nv) if structure == SINGLE else (nv, m)
    table, psi = np.zeros((1, order + 1, groups, inputs)), np.zeros((1, groups, b.size))
    W = np.zeros((1, b.size, nv) if structure == SINGLE else (1, nv, b.size))
    indices = np.ascontiguousarray(b.indices, dtype=np.int64)
    bound = 0.0
    for _ in range(2000):
        x = rng.normal(scale=1e6, size=(nv, m))
        T[SF.UNIT0, 0], T[SF.UNIT1, 0] = np.clip(x[:, 0], -1, 1), np.clip(x[:, 1], -1, 1)
        T[SF.SLIDE, 0] = [1.0, -1.0]
        onn.nodes(state.S, state.arrays[3], 0, indices, table, psi)
        onn.output_and_learning(state.S, *state.arrays[2:], 0, psi, W)
        bound += 5e-4 * 1.0
        assert np.all(np.isfinite(T[SF.OUT, 0]))
    assert np.all(np.abs(psi) <= 1.0 + 1e-12) and np.max(np.abs(W)) <= bound


def test_the_kernels_get_the_parameters_read_only():
    """P and K, what the blocks write once, reach the kernels as read-only views of the same memory: numba
    refuses to compile a kernel that writes them."""
    import numba

    from framework.layout import State

    state = State(1, 2, 2)
    S, G, P, K = state.arrays
    assert S.flags.writeable and G.flags.writeable and not P.flags.writeable and not K.flags.writeable
    state.params.T[PF.KP, 0] = [3.0, 4.0]
    assert list(P[PF.KP, 0, :2]) == [3.0, 4.0]

    @numba.njit
    def writes(P):
        P[0, 0, 0] = 1.0

    with pytest.raises(numba.core.errors.TypingError):
        writes(P)
