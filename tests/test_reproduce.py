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
    assert series["time"].shape == (200001,) and series["tracking_error"].shape == (200001, 2)


def test_ctc_matches_independent_sanity_figure(reproduction):
    # Issue 2: an independent closed-form simulation at these settings gave RMS ≈ [0.064, 0.148] rad.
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
