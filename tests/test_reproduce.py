"""The paper's claims, on the paper's values and the documented choices (one full run)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from framework.cli import main

pytestmark = pytest.mark.slow  # one full reproduction (four 20 s runs at 10 kHz)


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out)]) == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_outputs_and_schema(reproduction):
    out, metrics = reproduction
    for name in ("velocity.png", "tracking_error.png", "ctc_tosm.npz", "proposed_tosm.npz",
                 "ctc_sosm.npz", "proposed_sosm.npz"):
        assert (out / name).stat().st_size > 0, name
    for run in ("ctc", "proposed"):
        assert set(metrics["tracking"][run]) >= {"rms", "max"}
        assert len(metrics["tracking"][run]["rms"]) == 2
    for observer in ("tosm", "sosm"):
        assert len(metrics["velocity"][observer]["rms"]) == 2
        assert len(metrics["velocity"][observer]["chattering"]) == 2
    settings = metrics["settings"]
    assert settings["controller"]["kp"] == 20.0 and settings["controller"]["kd"] == 100.0
    assert settings["onn"]["learning_rate"] == 0.5 and settings["onn"]["order"] == 10
    assert (settings["observers"]["tosm"]["k1"], settings["observers"]["tosm"]["k2"],
            settings["observers"]["tosm"]["k3"]) == (90.0, 20.0, 50.0)
    series = np.load(out / "ctc_tosm.npz")
    # 20 s at 10 kHz, written at 1 kHz (every 10th tick; the metrics use every tick)
    assert metrics["series"] == {"written": "decimated", "every_nth_tick": 10}
    assert series["time"].shape == (20001,) and series["tracking_error"].shape == (20001, 2)
    np.testing.assert_allclose(np.diff(series["time"]), 1e-3, rtol=1e-9)


def test_ctc_matches_independent_sanity_figure(reproduction):
    # An independent closed-form simulation at these settings gives RMS ≈ [0.064, 0.148] rad.
    _, metrics = reproduction
    np.testing.assert_allclose(metrics["tracking"]["ctc"]["rms"], [0.064, 0.148], rtol=0.03)


def test_proposed_controller_halves_ctc_error_on_each_joint(reproduction):
    _, metrics = reproduction
    ctc = np.array(metrics["tracking"]["ctc"]["rms"])
    proposed = np.array(metrics["tracking"]["proposed"]["rms"])
    assert np.all(proposed <= 0.5 * ctc), (proposed, ctc)


def test_tosm_estimates_velocity_better_than_sosm(reproduction):
    _, metrics = reproduction
    assert np.all(np.array(metrics["velocity"]["tosm"]["rms"]) < np.array(metrics["velocity"]["sosm"]["rms"]))


def test_tosm_chatters_at_most_a_tenth_of_sosm(reproduction):
    _, metrics = reproduction
    tosm = np.array(metrics["velocity"]["tosm"]["chattering"])
    sosm = np.array(metrics["velocity"]["sosm"]["chattering"])
    assert np.all(tosm <= 0.1 * sosm), (tosm, sosm)


#: Relative tolerances against tests/golden/reproduce.json (three significant digits, so up to 0.5 % of
#: rounding): the tracking figures within 1 %, the sliding-mode velocity and chattering figures, which a change
#: of the arithmetic in its last bit moves in their third digit, within 3 %.
GOLDEN_TOLERANCE = {"tracking": 0.01, "velocity": 0.03}


def test_figures_equal_the_golden_file(reproduction):
    """Regenerate tests/golden/reproduce.json (3 significant digits) only for a change that is meant to move
    the reproduction's figures, and say so in the change."""
    from .conftest import ROOT

    _, metrics = reproduction
    golden = json.loads((ROOT / "tests" / "golden" / "reproduce.json").read_text())
    for group, tolerance in GOLDEN_TOLERANCE.items():
        for run, quantities in golden[group].items():
            for quantity, expected in quantities.items():
                np.testing.assert_allclose(metrics[group][run][quantity], expected, rtol=tolerance,
                                           err_msg=f"{group}.{run}.{quantity}")
