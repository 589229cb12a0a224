"""The observers' on-line adaptation: its kernels against their laws, and what it does on plants it was not told.

The gain adaptation (L = ρ L₀, ρ driven by the output error against the
sensor's accuracy) and the TOSM observer's model-free twin are stated in
framework/observers/sliding_mode.py and docs/sensing.md.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from framework.config import from_dict, with_child
from framework.control_loop import ControlLoop
from framework.kernels import observers
from framework.kernels.observers import TAYLOR, TOSM
from framework.layout import GF, KF, PF, SF
from framework.metrics import tracking_metrics, velocity_metrics
from framework.plants import RigidBodyPlant
from framework.scenario import Scenario
from framework.sensor import Sampler
from framework.simulation import run_scenario
from framework.studies.check_defaults import realistic
from framework.studies.track import config_for, with_overrides

from .utils import SPINNER, state_for

# -- kernels -------------------------------------------------------------------------


def _adapt(state, j, e1, h, second_order=False):
    """The observer's gains at joint j of scenario 0 and ρ's update (kernel ``adapted_gains``)."""
    return observers.adapted_gains(state.S, state.arrays[2], 0, j, e1, h, second_order, PF.K1, SF.GAIN_SCALE,
                                   SF.SCALE_BASE, PF.SCALE_MIN, PF.SCALE_MAX)


@pytest.mark.parametrize("second_order", [False, True])
def test_adapted_gains_follow_the_scale_and_the_scale_follows_its_law(paper_model, second_order):
    state = state_for(paper_model)
    params = state.params
    T = state.T
    h, up, down = 1e-3, 1000.0, 1.0
    params.T[PF.K1, 0], params.T[PF.K2, 0], params.T[PF.K3, 0] = [2.0, 3.0], [20.0, 30.0], [50.0, 60.0]
    params.T[PF.ACCURACY, 0] = 1e-4
    params.T[PF.SCALE_MIN, 0], params.T[PF.SCALE_MAX, 0] = 1e-3, 1.5
    params.P[PF.ADAPT_UP, 0], params.P[PF.ADAPT_DOWN, 0], params.P[PF.ADAPT_EPISODE, 0] = up, down, 1e9
    for rho, e1 in [(0.25, 1e-3), (0.25, 1e-6), (1.2, 1e-2), (1.1e-3, 0.0)]:
        T[SF.GAIN_SCALE, 0], T[SF.SCALE_BASE, 0] = rho, 0.0
        k1, k2, k3 = _adapt(state, 1, e1, h, second_order)
        if second_order:
            expected = (3.0 * np.sqrt(rho), 30.0 * rho, 0.0)
            discrete = observers.DISCRETE_ACCURACY * expected[1] * h * h
        else:
            expected = (3.0 * rho ** (1 / 3), 30.0 * rho ** (2 / 3), 60.0 * rho)
            discrete = observers.DISCRETE_ACCURACY * expected[2] * h ** 3
        np.testing.assert_allclose((k1, k2, k3), expected, rtol=1e-14)
        grown = rho * (1 + h * up) if abs(e1) > 1e-4 + discrete else rho * (1 - h * down)
        assert T[SF.GAIN_SCALE, 0, 1] == pytest.approx(min(max(grown, 1e-3), 1.5), rel=1e-14)


def test_the_scale_grows_by_the_episode_factor_at_most_while_the_error_stays_high(paper_model):
    """A frozen reading looks like a plant the observer cannot follow: within one excursion of |e1| above
    the accuracy, ρ stops at ADAPT_EPISODE times where it started, or at 1 (L = L₀) if that is more; once
    |e1| is back below, it decays and a new excursion may grow again."""
    state = state_for(paper_model)
    params = state.params
    T = state.T
    h = 1e-3
    params.T[PF.K1, 0], params.T[PF.K2, 0], params.T[PF.K3, 0], params.T[PF.ACCURACY, 0] = 2.0, 2.12, 1.1, 1e-4
    params.T[PF.SCALE_MIN, 0], params.T[PF.SCALE_MAX, 0] = 1e-6, 1e6
    params.P[PF.ADAPT_UP, 0], params.P[PF.ADAPT_DOWN, 0], params.P[PF.ADAPT_EPISODE, 0] = 1000.0, 1.0, 30.0
    for start, cap in ((0.1, 3.0), (0.01, 1.0)):  # 30 × the start, or L₀
        T[SF.GAIN_SCALE, 0], T[SF.SCALE_BASE, 0] = start, 0.0
        for _ in range(50):  # 50 ms above: without the cap ρ would grow 2⁵⁰-fold
            _adapt(state, 0, 1.0, h)
        assert T[SF.GAIN_SCALE, 0, 0] == pytest.approx(cap, rel=1e-12) and T[SF.SCALE_BASE, 0, 0] == start
    _adapt(state, 0, 0.0, h)  # back below: the excursion ends
    assert T[SF.SCALE_BASE, 0, 0] == 0.0 and T[SF.GAIN_SCALE, 0, 0] == pytest.approx(1 - h, rel=1e-12)
    _adapt(state, 0, 1.0, h)
    assert T[SF.GAIN_SCALE, 0, 0] == pytest.approx((1 - h) * 2, rel=1e-12)


def _twin_state(paper_model, scale_model, scale_free):
    state = state_for(paper_model)
    params = state.params
    C, T, J = state.C, state.T, state.J
    I = params.I
    I[KF.OBSERVER, 0], I[KF.DISCRETISATION, 0], I[KF.ADAPTIVE, 0], I[KF.TWIN, 0] = TOSM, TAYLOR, 1, 1
    params.I[KF.INTERNAL_STEPS, 0] = 1
    params.P[PF.OBSERVER_STEP, 0] = 1e-3
    C[SF.Y, 0], C[SF.X1, 0], T[SF.X2, 0], T[SF.Z, 0] = [0.1, 0.2], [0.1, 0.2], [0.5, -0.5], [1.0, 2.0]
    gain = params.T
    for gains in (PF.K1, PF.KF1):
        gain[gains, 0], gain[gains + 1, 0], gain[gains + 2, 0] = 2.0, 2.12, 1.1
    params.P[PF.ADAPT_EPISODE, 0] = 1e9
    for (start, low, high), value in (((PF.SCALE_START, PF.SCALE_MIN, PF.SCALE_MAX), scale_model),
                                      ((PF.SCALE_START_F, PF.SCALE_MIN_F, PF.SCALE_MAX_F), scale_free)):
        gain[start, 0], gain[low, 0], gain[high, 0] = value, 0.0, 1e9  # ρ's start and bounds
    J[GF.MODEL_FREE, 0] = 0
    return state


def test_the_twin_gives_the_estimate_where_its_bound_is_below_half_the_models(paper_model):
    f = np.array([3.0, -4.0])
    state = _twin_state(paper_model, scale_model=100.0, scale_free=[10.0, 80.0])  # joint 0: 10 < 50; joint 1: no
    observers.sliding_mode_step(*state.arrays, f)
    C, T, J = state.C, state.T, state.J
    assert list(J[GF.MODEL_FREE, 0]) == [1, 0]
    assert T[SF.X2, 0, 0] == T[SF.XF2, 0, 0] and C[SF.X1, 0, 0] == C[SF.XF1, 0, 0]
    assert T[SF.Z, 0, 0] == T[SF.XF3, 0, 0] - f[0]  # the twin's q̈ estimate minus the model's prediction
    assert T[SF.X2, 0, 1] == T[SF.XM2, 0, 1] and T[SF.Z, 0, 1] == T[SF.ZM, 0, 1]
    # Both banks started from the estimate as set (x̂2 = 0.5, ẑ = 1 on joint 0) and took one step each:
    # the model's bank with f, the twin without (its q̈ estimate started at ẑ, so it misses f).
    assert T[SF.XM2, 0, 0] == pytest.approx(0.5 + 1e-3 * (f[0] + 1.0), abs=1e-12)
    assert T[SF.XF2, 0, 0] == pytest.approx(0.5 + 1e-3 * 1.0, abs=1e-12)
    # Back to the model once its bound is below half the twin's.
    T[SF.GAIN_SCALE, 0, 0], T[SF.GAIN_SCALE_F, 0, 0] = 1.0, 10.0
    observers.sliding_mode_step(*state.arrays, f)
    assert J[GF.MODEL_FREE, 0, 0] == 0 and T[SF.X2, 0, 0] == T[SF.XM2, 0, 0]


# -- on a plant the controller's model does not describe --------------------------------------

def _spinner_run(tmp_path, armature: float) -> tuple[ControlLoop, float]:
    """CTC + TOSM (derived, adaptive gains) on the spinner, the plant with ``armature`` [kg·m²] the model
    lacks, a 2¹⁶-count encoder with quarter-count noise at 1 kHz, 3 s: the loop and the velocity
    estimate's RMS error over t ≥ 1 s."""
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER)
    zero = dict(viscous_friction=0.0, coulomb_friction=0.0, load_disturbance=0.0, payload_mass=0.0,
                mass_mismatch=0.0, armature=armature)
    config = from_dict({"robot": {"urdf": str(path)}, "uncertainty": zero,
                        "simulation": {"duration": 3.0, "control_period": 1e-3, "plant_step": 1e-4},
                        "sensor": {"counts_per_revolution": 2 ** 16, "noise": 2.4e-5}})
    scenario = Scenario.from_config(config)
    run = scenario.build("ctc", "tosm")
    loop = ControlLoop(scenario.nominal_model, run.observer, run.controller, control_period=1e-3,
                       trajectory=scenario.trajectory)
    plant = RigidBodyPlant([run.plant_model], [run.uncertainty], control_period=1e-3, plant_step=1e-4)
    sampler = Sampler([run.sensor], run.plant_model, 1e-3)
    plant.reset(run.initial_position[None], run.initial_velocity[None])
    measured = sampler.read(plant.positions())[0].copy()
    loop.reset(measured)
    errors = []
    for k in range(3000):
        loop.step(measured)
        if k >= 1000:
            errors.append(loop.estimate.velocity[0] - plant.velocities()[0, 0])
        plant.step(loop.torque[None])
        measured = sampler.read(plant.positions())[0].copy()
    return loop, float(np.sqrt(np.mean(np.square(errors))))


def test_the_twin_takes_over_where_the_plants_rotor_inertia_dwarfs_the_models_link(tmp_path):
    """Armature 20 × the link's inertia: the model predicts 21 × the acceleration a torque change gives,
    and the model-free twin, which needs a bound on q⃛ only, gives the estimate. On the model's own plant
    the TOSM observer keeps it. Either way the velocity estimate stays within 0.01 rad/s RMS."""
    heavy, heavy_rms = _spinner_run(tmp_path, armature=4.0)
    exact, exact_rms = _spinner_run(tmp_path, armature=0.0)
    assert heavy.state.J[GF.MODEL_FREE, 0, 0] == 1
    assert exact.state.J[GF.MODEL_FREE, 0, 0] == 0
    assert heavy_rms < 0.01 and exact_rms < 0.01, (heavy_rms, exact_rms)


# -- the targets on arms with what URDFs leave out (check-defaults --mismatch realistic) -------

#: One serial 6-DOF arm, one 7-DOF arm, one with a continuous joint.
ARMS = ("ur5", "panda", "double_pendulum_continuous")


@pytest.mark.slow
@pytest.mark.parametrize("robot", ARMS)
def test_targets_under_armature_damping_and_dry_friction(robot):
    """Armature 0.1, damping 1, dry friction 1 on every joint, 1 kHz, 2¹⁶ counts with noise, 5 s: no run
    diverges; the TOSM estimate's RMS error is ≤ 0.02 rad/s on every joint with both controllers and below
    the finite difference's on the median joint; the fixed gains (adaptive_gains off) do at least 2 × worse
    on the worst joint, so the adaptation is what meets the target; and on every joint that moves under CTC
    (its velocity RMS over the metrics window above a tenth of the reference's; a joint below is one that
    dry friction holds still under either controller, docs/robots.md), the proposed controller's tracking
    RMS is at most CTC's."""
    config = realistic(with_overrides(config_for(robot=robot), 5.0))
    scenario = Scenario.from_config(config)
    fixed = Scenario.from_config(dataclasses.replace(
        config, observers=dataclasses.replace(config.observers, adaptive_gains=False)))
    tracked = {}
    for controller in ("ctc", "proposed"):
        logs = {o: run_scenario(scenario, controller, o) for o in ("tosm", "fd")}
        assert not any(log.diverged for log in logs.values())
        tosm, fd = (np.array(velocity_metrics(logs[o], 1.0)["rms"]) for o in ("tosm", "fd"))
        assert np.all(tosm <= 0.02), (controller, tosm)
        assert np.median(tosm) < np.median(fd), (controller, tosm, fd)
        before = np.array(velocity_metrics(run_scenario(fixed, controller, "tosm"), 1.0)["rms"])
        assert np.max(before) >= 2 * np.max(tosm), (controller, before, tosm)
        tracked[controller] = logs["tosm"]
    ctc, proposed = (np.array(tracking_metrics(tracked[c], 1.0)["rms"]) for c in ("ctc", "proposed"))
    window = tracked["ctc"].time >= 1.0
    speed = np.sqrt(np.mean(tracked["ctc"].velocity[window] ** 2, axis=0))
    reference = scenario.trajectory.sample(tracked["ctc"].time[window]).velocity
    moving = speed > 0.1 * np.sqrt(np.mean(reference ** 2, axis=0))
    assert np.any(moving)
    assert np.all(proposed[moving] <= ctc[moving]), (ctc, proposed, speed)


@pytest.mark.slow
@pytest.mark.parametrize("realistic_plant", [False, True])
def test_a_frozen_reading_on_an_arm_with_adapted_gains(realistic_plant):
    """A 50 ms freeze of the encoder at t = 2 s on ur5 (proposed controller, TOSM observer with adapted gains):
    the gains rise while it lasts (it looks like a plant the observer cannot follow), but the run does not
    diverge and the worst joint's tracking RMS stays within 1.5 × the fault-free run's (measured 1.13 × with
    ideal sensing at 10 kHz, 1.02 × with the realistic plant at 1 kHz; docs/errors.md). The controller's structured
    adaptation is off: its subject is the observer's gains (tests/test_adaptation.py has the same freeze with
    it)."""
    config = with_overrides(config_for(robot="ur5"), 5.0)
    config = dataclasses.replace(config, controller=with_child(config.controller, "proposed", dataclasses.replace(
        config.controller.proposed, payload=False, drives=False)))
    if realistic_plant:
        config = realistic(config)
    frozen = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, stuck_start=2.0,
                                                                    stuck_duration=0.05))
    clean = tracking_metrics(run_scenario(Scenario.from_config(config), "proposed", "tosm"), 1.0)["rms"]
    log = run_scenario(Scenario.from_config(frozen), "proposed", "tosm")
    assert not log.diverged
    assert max(tracking_metrics(log, 1.0)["rms"]) <= 1.5 * max(clean)
