"""reproduce forces (issue 39): its numbers against the independent ones it sets them beside."""

from __future__ import annotations

import numpy as np
import pytest

from mechtol.reproduce.forces import closed_form_torque, forces_study


@pytest.fixture(scope="module")
def study():
    return forces_study(samples=2000, seed=5)


def test_the_torque_agrees_with_virtual_work_and_its_closed_form(study):
    # both exact: only round-off parts them (1e-9 of the peak)
    for s in study["studies"].values():
        peak = abs(s["quantities"]["effort_theta2"]["peak"])
        assert s["virtual_work_difference"] <= 1e-9 * peak
    s = study["studies"]["slider_crank_forces"]
    assert s["closed_form_difference"] <= 1e-9 * abs(s["closed_form_peak"])
    nominal = np.array(s["quantities"]["effort_theta2"]["nominal"])
    assert np.max(np.abs(nominal - closed_form_torque(s["values"]))) <= 1e-9 * np.max(np.abs(nominal))


def test_each_band_is_checked_by_monte_carlo(study):
    # 2,000 samples per position: a standard deviation's standard error is 1.6 %; |z| below 4.5 over
    # the 5 x 14 checks (a family-wise 5 % level is |z| < 3.4; 4.5 leaves room for the nonlinearity)
    for s in study["studies"].values():
        for q in s["quantities"].values():
            assert not any(any(f.values()) for f in q["mc_check"]["failed"])
            assert max(abs(z) for z in q["mc_check"]["z"]) < 4.5
            assert sum(q["shares_at_peak"].values()) == pytest.approx(1.0)
            assert q["band_at_peak"] <= q["worst_case_at_peak"] + 1e-12


def test_the_dynamic_torque_peaks_higher_than_the_static(study):
    # the same mechanism and load: the static peak is the closed form's on the same grid, and inertia
    # at 100 rad/s raises it (the independent Newton-Euler of tests/model/test_forces.py: by 42 %)
    static, dynamic = (study["studies"][k]["quantities"]["effort_theta2"] for k in ("slider_crank_forces",
                                                                                  "slider_crank_dynamics"))
    exact = closed_form_torque(study["studies"]["slider_crank_forces"]["values"])
    assert static["peak"] == pytest.approx(exact[np.argmax(np.abs(exact))], rel=1e-9)
    assert abs(dynamic["peak"]) > 1.3 * abs(static["peak"])
