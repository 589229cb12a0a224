"""Slotine-Li adaptive control: its regressor against RNEA and Pinocchio's Coriolis matrix, its projection, and
runs with an unknown payload against CTC with the description's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from framework.config import load_config, with_child
from framework.controllers.slotine_li import SlotineLiController
from framework.identification.regressor import pseudo_inertia
from framework.model import RobotModel
from framework.robots import load_example_robot
from framework.scenario import Scenario
from framework.simulation import run_scenario, simulate_scenarios
from framework.studies.track import as_described, config_for, with_overrides

from .conftest import PAPER_CONFIG, PAPER_URDF
from .utils import with_drives


def controller_of(model: RobotModel, smoothing: float = 0.05) -> SlotineLiController:
    return SlotineLiController(model, 1.0, 1.0, 0.0, smoothing, (1e-3, 1e3), np.inf)


@pytest.fixture(scope="module", params=["paper", "ur5"])
def robot(request) -> RobotModel:
    rng = np.random.default_rng(7)
    model = RobotModel.from_urdf(PAPER_URDF) if request.param == "paper" else load_example_robot("ur5", (), False)
    return with_drives(model, rng)


def test_at_the_reference_velocity_the_regressor_times_theta_is_rnea_with_the_drive_terms(robot):
    """q̇_r = q̇: τ_known + Y θ = RNEA(q, q̇, q̈_r) (armature included) + b q̇ + F tanh(q̇ / ε), to 1e-9 relative,
    at seeded states."""
    controller = controller_of(robot)
    theta = controller.regressor.parameters()
    pm, rng = robot.model, np.random.default_rng(3)
    data = pm.createData()
    for _ in range(5):
        q = robot.random_configuration(rng)
        v, a = rng.normal(size=(2, robot.nv))
        Y, known = controller.regressor_matrix(q, v, v, a)
        expected = pin.rnea(pm, data, q, v, a) + pm.damping * v + pm.friction * np.tanh(v / 0.05)
        assert np.max(np.abs(known + Y @ theta - expected)) <= 1e-9 * max(1.0, float(np.max(np.abs(expected))))


def test_the_regressor_takes_the_coriolis_matrix_at_the_velocity_times_the_reference_velocity(robot):
    """q̇_r ≠ q̇: τ_known + Y θ = M q̈_r + C(q, q̇) q̇_r + g + drive terms at q̇_r, C Pinocchio's
    computeCoriolisMatrix (the one with Ṁ − 2C skew), to 1e-9 relative."""
    controller = controller_of(robot)
    theta = controller.regressor.parameters()
    pm, rng = robot.model, np.random.default_rng(4)
    data, zero = pm.createData(), np.zeros(robot.nv)
    for _ in range(5):
        q = robot.random_configuration(rng)
        v, v_r, a_r = rng.normal(size=(3, robot.nv))
        gravity = pin.rnea(pm, data, q, zero, zero).copy()
        inertial = pin.rnea(pm, data, q, zero, a_r) - gravity
        coriolis = pin.computeCoriolisMatrix(pm, data, q, v) @ v_r
        expected = inertial + coriolis + gravity + pm.damping * v_r \
            + pm.friction * np.tanh(v_r / 0.05)
        Y, known = controller.regressor_matrix(q, v, v_r, a_r)
        assert np.max(np.abs(known + Y @ theta - expected)) <= 1e-9 * max(1.0, float(np.max(np.abs(expected))))


def test_the_projection_makes_any_estimate_a_body_within_the_bounds_and_keeps_a_consistent_one(robot):
    """Seeded arbitrary θ (negative masses, drive terms and eigenvalues): the projection has a positive
    semidefinite pseudo-inertia (to 1e-12 of its scale), a mass within [min, max] and drive terms within
    [0, bound]; projecting again changes nothing (to 1e-12), nor does projecting the description's own θ."""
    bounds = np.linspace(0.5, 3.0, 3 * robot.nv)
    low = 0.5 * robot.model.inertias[robot.model.njoints - 1].mass  # the description's last body within bounds
    controller = SlotineLiController(robot, 1.0, 1.0, 0.0, 0.05, (low, 4.0), bounds)
    layout, rng = controller.layout, np.random.default_rng(5)
    for _ in range(50):
        theta = rng.normal(scale=3.0, size=layout.size)
        projected = controller.project(theta)
        J = pseudo_inertia(projected[layout.payload])
        assert np.linalg.eigvalsh(J).min() >= -1e-12 * max(1.0, float(np.abs(J).max()))
        assert low - 1e-12 <= projected[layout.payload.start] <= 4.0 + 1e-12
        drives = projected[layout.drives]
        assert np.all(drives >= 0.0) and np.all(drives <= bounds)
        np.testing.assert_allclose(controller.project(projected), projected, rtol=0, atol=1e-12 * max(
            1.0, float(np.abs(projected).max())))
    described = controller.regressor.parameters()
    described[layout.drives] = np.minimum(described[layout.drives], bounds)
    np.testing.assert_allclose(controller.project(described), described, atol=1e-12)


def paper_with_payload(duration: float, payload: float = 0.5, adaptation_time: float | None = None):
    """The paper's arm as described plus a payload the controller's model lacks, at 1 kHz, exact velocity (the
    default adaptation time unless one is given)."""
    config = as_described(with_overrides(load_config(PAPER_CONFIG), duration=duration, rate_hz=1000.0))
    section = config.controller.slotine_li
    controller = with_child(config.controller, "slotine_li", section if adaptation_time is None else
                            dataclasses.replace(section, adaptation_time=adaptation_time))
    config = dataclasses.replace(config, controller=controller,
                                 uncertainty=dataclasses.replace(config.uncertainty, payload_mass=payload),
                                 simulation=dataclasses.replace(config.simulation, plant_step=1e-4))
    return Scenario.from_config(config)


def window_rms(log, start: float, end: float) -> float:
    kept = (log.time >= start) & (log.time < end)
    return float(np.sqrt(np.mean(log.tracking_error[kept] ** 2)))


@pytest.mark.slow
def test_with_an_unknown_payload_it_tracks_closer_than_ctc_with_the_description():
    """The paper's arm with a 0.5 kg payload its model lacks, exact velocity, 4 s at 1 kHz: over t ∈ [2, 4] s
    Slotine-Li's tracking RMS is below half CTC's (measured 0.27 ×); its estimates are logged at every tick, and
    the payload body's mass, from the model's 1.0 kg, ends within 0.4 × that error of the plant's 1.5 kg
    (measured 1.60 kg: 0.2 ×)."""
    scenario = paper_with_payload(4.0)
    ctc = run_scenario(scenario, "ctc", "true")
    adaptive = run_scenario(scenario, "slotine-li", "true")
    assert ctc.diverged is None and adaptive.diverged is None
    assert window_rms(adaptive, 2.0, 4.0) < 0.5 * window_rms(ctc, 2.0, 4.0)
    names = adaptive.meta["parameter_names"]
    mass = adaptive.parameter_estimate[:, names.index("payload.m")]
    assert mass[0] == pytest.approx(1.0) and adaptive.meta["estimates"]["plant_mass"] == pytest.approx(1.5)
    assert len(mass) == len(adaptive.time) and np.all(np.isfinite(adaptive.parameter_estimate))
    assert abs(mass[-1] - 1.5) < 0.4 * abs(mass[0] - 1.5)


def test_under_a_deliberately_bad_gain_the_estimate_stays_a_body_with_drive_terms_at_least_zero():
    """Γ thousands of times too fast (adaptation time 1e-4 s), 1 s: at every tick the logged estimate has a
    mass within its bounds, a positive semidefinite pseudo-inertia and drive terms ≥ 0."""
    scenario = paper_with_payload(1.0, adaptation_time=1e-4)
    log = run_scenario(scenario, "slotine-li", "true")
    names = log.meta["parameter_names"]
    estimate = log.parameter_estimate
    assert len(estimate) == len(log.time)
    mass = estimate[:, names.index("payload.m")]
    assert np.all(mass >= 0.1 - 1e-12) and np.all(mass <= 3.0 + 1e-9)  # the paper arm's default bounds
    drives = estimate[:, [i for i, n in enumerate(names) if n.split(".")[0] in ("armature", "damping", "friction")]]
    assert np.all(drives >= 0.0)
    for row in estimate[:: max(1, len(estimate) // 100)]:
        J = pseudo_inertia(row[:10])
        assert np.linalg.eigvalsh(J).min() >= -1e-12 * max(1.0, float(np.abs(J).max()))


def test_a_batch_runs_a_python_controller_one_scenario_at_a_time_with_the_numbers_of_each_alone(tmp_path):
    """simulate_scenarios (what the studies call) with two seeds of ur5: each log equals its scenario's run
    alone, bit for bit, and carries its estimates."""
    config = with_overrides(config_for(robot="ur5"), duration=0.02)
    scenarios = [Scenario.from_config(dataclasses.replace(config, simulation=dataclasses.replace(
        config.simulation, seed=seed))) for seed in (1, 2)]
    together = simulate_scenarios(scenarios, "slotine-li", "tosm")
    for scenario, log in zip(scenarios, together, strict=True):
        alone = run_scenario(scenario, "slotine-li", "tosm")
        assert np.array_equal(log.torque, alone.torque)
        assert np.array_equal(log.parameter_estimate, alone.parameter_estimate)
    log.save_npz(tmp_path / "run.npz")
    saved = np.load(tmp_path / "run.npz")
    assert saved["parameter_estimate"].shape == (len(log.time), len(saved["parameter_names"]))


@pytest.mark.slow
def test_on_ur5_the_error_falls_below_ctcs_and_the_payload_mass_estimate_approaches_the_plants():
    """ur5 as described plus a 2 kg payload, exact velocity, no torque limits, 5 s at 1 kHz, the default
    adaptation time: the tracking RMS over t ∈ [3, 5] s is below half its first second's (measured 0.34 ×) and
    below a third of CTC's there (measured 0.23 ×, CTC with the description's payload body); the mass estimate's
    error to the plant's falls below a quarter of its start (measured 0.12 ×)."""
    config = as_described(with_overrides(config_for(robot="ur5"), duration=5.0, rate_hz=1000.0,
                                         torque_limits=False))
    config = dataclasses.replace(config, uncertainty=dataclasses.replace(config.uncertainty, payload_mass=2.0))
    scenario = Scenario.from_config(config)
    log, ctc = run_scenario(scenario, "slotine-li", "true"), run_scenario(scenario, "ctc", "true")
    assert log.diverged is None and ctc.diverged is None
    assert window_rms(log, 3.0, 5.0) < 0.5 * window_rms(log, 0.0, 1.0)
    assert window_rms(log, 3.0, 5.0) < window_rms(ctc, 3.0, 5.0) / 3
    found = log.meta["estimates"]
    start = abs(found["model_mass"] - found["plant_mass"])
    assert abs(found["estimated_mass"] - found["plant_mass"]) < 0.25 * start


def test_a_tick_whose_torque_the_limit_saturates_leaves_the_estimate_as_it_was(robot):
    """With a torque limit below the torque asked, a step changes nothing of θ̂; without one, the same step
    moves it (the adaptation gain is the identity)."""
    from framework.controllers.controller import ReferencePoint
    from framework.observers.observer import Estimate

    rng = np.random.default_rng(8)
    q = robot.random_configuration(rng)
    v, vd, ad = rng.normal(size=(3, robot.nv))
    reference = ReferencePoint(robot.integrate(q, 0.1 * rng.normal(size=robot.nv)), vd, ad)
    for limit, moves in ((1e-9, False), (None, True)):
        controller = SlotineLiController(robot, 1.0, 1.0, 1.0, 0.05, (1e-3, 1e3), np.inf, torque_limit=limit)
        before = controller.theta.copy()
        controller.step(q, Estimate(q, v, np.zeros(robot.nv)), reference, 1e-3)
        assert (not np.array_equal(controller.theta, before)) == moves


def test_the_added_inertia_is_the_change_of_the_mass_matrix_diagonal_and_the_room_holds_it(robot):
    """``added_inertia_rows`` against CRBA: A (θ − θ_description) equals the diagonal of M(q) of a model carrying
    θ's payload body and armature minus the description's (to 1e-9 relative); and ``within_room`` leaves a wild
    estimate within every joint's room at that q, physically consistent and within its bounds."""
    rng = np.random.default_rng(11)
    room = np.full(robot.nv, 1e-3)
    controller = SlotineLiController(robot, 1.0, 1.0, 1.0, 0.05, (1e-3, 1e3), np.inf, inertia_room=room)
    layout, pm = controller.layout, robot.model
    for _ in range(4):
        q = robot.random_configuration(rng)
        theta = controller.project(controller.initial + rng.normal(scale=0.3, size=layout.size))
        changed = pm.copy()
        if layout.has_payload:
            changed.inertias[controller.regressor.body] = pin.Inertia.FromDynamicParameters(theta[layout.payload])
        changed.armature = theta[layout.drives][:robot.nv].copy()
        expected = (np.diag(pin.crba(changed, changed.createData(), q))
                    - np.diag(pin.crba(pm, pm.createData(), q)))
        added = controller.added_inertia_rows(q) @ (theta - controller.initial)
        np.testing.assert_allclose(added, expected, rtol=0, atol=1e-9 * max(1.0, float(np.abs(expected).max())))
        assert np.any(added > room)  # the wild estimate is over the room: within_room has work to do
        held = controller.within_room(theta, q)
        assert np.all(controller.added_inertia_rows(q) @ (held - controller.initial) <= room + 1e-12)
        np.testing.assert_allclose(controller.project(held), held, rtol=0, atol=1e-10)


@pytest.mark.slow
def test_on_kinovas_benchmark_plant_a_quantised_encoder_does_not_drive_the_estimate_out_of_the_limits():
    """kinova, the robustness benchmark's draw 0 with a 2¹⁶-count encoder at 1 kHz (its plant has 10⁻⁴ kg·m²
    wrists and rotor inertias up to 0.13 kg·m²), 1.2 s: without the room the payload's estimated inertia passes
    1 kg·m² by 0.7 s and joints 1, 4 and 6 pass 1.5 × their velocity limits (up to 5.7 ×); with it the run
    stays within them and its payload estimate adds at most its room to any joint."""
    from framework.studies.robustness import Settings, study_of

    settings = Settings(("kinova",), 1, ("quantised-1k",), 1.2, controller="slotine-li")
    study = study_of("kinova", "quantised-1k", settings)
    scenario = Scenario.from_config(study.config(0))
    log = run_scenario(scenario, "slotine-li", "tosm")
    assert log.diverged is None
    limits = scenario.nominal_model.velocity_limits
    assert np.all(np.max(np.abs(log.velocity), axis=0) <= 1.5 * limits)
    controller = SlotineLiController.from_config(scenario)
    assert np.all(np.isfinite(controller.inertia_room))
    for k in range(0, len(log.time), 100):
        q = log.measured_position[k]
        added = controller.added_inertia_rows(q) @ (log.parameter_estimate[k] - controller.initial)
        assert np.all(added <= controller.inertia_room * (1 + 1e-9))


def test_the_drive_terms_start_at_the_described_dissipation_taken_at_the_compensations_velocity():
    """xarm7 states a damping (2–10 N·m·s/rad) and friction on every joint, more on some than the sampled loop
    holds at Λ: the estimate starts at the description's damping and friction on every joint (none clipped),
    because the drive terms are taken at the compensation's q̇_c = θ q̇_d + λ e, whose λ and θ are
    framework/controllers/dissipation.py's; on a robot that states none (ur5) they are Λ and 1 (q̇_r)."""
    from framework.api import robot_config

    scenario = Scenario.from_config(robot_config("xarm7", duration=2.0))
    controller = SlotineLiController.from_config(scenario)
    layout, model = controller.layout, scenario.nominal_model.model
    nv = scenario.nominal_model.nv
    drives = controller.initial[layout.drives].reshape(3, nv)
    np.testing.assert_allclose(drives[1], model.damping, rtol=1e-12)
    np.testing.assert_allclose(drives[2], model.friction, rtol=1e-12)
    assert np.any(model.damping * controller.slope > controller.drive_bounds[nv:2 * nv] * controller.drive_gain)
    assert np.any(controller.drive_gain < controller.slope)  # the compensation lowered λ below Λ somewhere
    np.testing.assert_allclose(controller.drive_gain, scenario.compensation.gain)
    np.testing.assert_allclose(controller.drive_share, scenario.compensation.share)
    ur5 = SlotineLiController.from_config(Scenario.from_config(robot_config("ur5", duration=2.0)))
    np.testing.assert_array_equal(ur5.drive_gain, ur5.slope)
    np.testing.assert_array_equal(ur5.drive_share, np.ones(ur5.model.nv))
