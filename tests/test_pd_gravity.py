"""PD + gravity (Takegaki-Arimoto): the kernel against its law, a regulation task against its Lyapunov argument,
and the baseline beside CTC on a moving reference."""

from __future__ import annotations

import numpy as np
import pytest

from framework.config import ConfigError, from_dict
from framework.kernels import controllers
from framework.layout import KF, PF, SF
from framework.metrics import tracking_metrics
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.track import as_described, config_for, with_overrides

from .conftest import PAPER_CONFIG
from .utils import state_for


def test_the_kernel_forms_the_pd_torque_and_rnea_at_rest(paper_model):
    """front: a_ref = 0 and OUT = K_P e + K_D ė; torque: τ = RNEA(y, 0, 0) + OUT, to rounding."""
    rng = np.random.default_rng(2)
    state = state_for(paper_model)
    params = state.params
    y, x2, qd, vd, ad = rng.normal(size=(5, 2))
    state.C[SF.Y, 0], state.T[SF.X2, 0] = y, x2
    params.T[PF.KP, 0], params.T[PF.KD, 0], params.T[PF.LIMIT, 0] = [40.0, 20.0], [4.0, 2.0], 1e9
    params.I[KF.PD, 0] = 1
    R = np.array([[qd, vd, ad]])
    dummy = np.zeros((1, 1, 1))
    controllers.front(*state.arrays, R, 0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 1, 1)), dummy, dummy)
    assert np.array_equal(state.T[SF.ACMD, 0], [0.0, 0.0])
    pd = np.array([40.0, 20.0]) * (qd - y) + np.array([4.0, 2.0]) * (vd - x2)
    np.testing.assert_allclose(state.T[SF.OUT, 0], pd, rtol=1e-14)
    gravity = paper_model.gravity(y)
    controllers.torque(*state.arrays, gravity)
    np.testing.assert_allclose(state.T[SF.TAU, 0], gravity + pd, rtol=1e-14)


def test_regulation_reaches_the_set_point_with_no_steady_error():
    """A constant reference on the paper's arm, its exact model, the true velocity: with gravity compensated the
    equilibrium is the set point (Takegaki-Arimoto), within 1e-6 rad after 8 s."""
    config = as_described(from_dict({"robot": {"urdf": str(PAPER_CONFIG.parent.parent / "urdf" / "paper_2dof.urdf")},
                                     "simulation": {"duration": 8.0, "control_period": 1e-3, "plant_step": 1e-4},
                                     "trajectory": {"kind": "sinusoid", "amplitude": 0.0, "angular_frequency": 0.0,
                                                    "offset": [0.3, -0.4]},
                                     "initial_state": {"position_error": [0.2, -0.1]}}))
    log = run_scenario(Scenario.from_config(config), "pd-gravity", "true")
    assert log.diverged is None
    np.testing.assert_allclose(log.tracking_error[-1], 0.0, atol=1e-6)
    assert np.max(np.abs(log.tracking_error[0])) == pytest.approx(0.2)


def test_on_a_moving_reference_ctc_tracks_closer_than_pd_gravity():
    """ur5's default reference and uncertainty, TOSM, 3 s: on the median joint PD + gravity's error is above
    CTC's (it leaves the inertial and Coriolis torques to the feedback; measured 2.9 ×, single joints 0.4-7.6 ×:
    CTC's model misses the payload), and it stays within the limits."""
    config = with_overrides(config_for(robot="ur5"), duration=3.0)
    scenario = Scenario.from_config(config)
    pd = run_scenario(scenario, "pd-gravity", "tosm")
    ctc = run_scenario(scenario, "ctc", "tosm")
    assert pd.diverged is None and not pd.meta["limits"]["left"]
    ratio = np.array(tracking_metrics(pd, 1.0)["rms"]) / np.array(tracking_metrics(ctc, 1.0)["rms"])
    assert np.median(ratio) > 1.0, ratio


def test_its_table_sets_the_gains():
    config = from_dict({"controller": {"pd_gravity": {"kp": [100.0, 50.0], "kd": 10.0}}})
    assert config.controller.pd_gravity.kp == (100.0, 50.0) and config.controller.pd_gravity.kd == 10.0
    with pytest.raises(ConfigError, match="controller.pd_gravity.kp"):
        from_dict({"controller": {"pd_gravity": {"kp": 0.0}}})
