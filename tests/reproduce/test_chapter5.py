"""Chapter 5 reproductions against the thesis (Tables 5.1, 5.2)."""

import tomllib

import pytest

from mechtol.reproduce import chapter5, thesis
from mechtol.reproduce.chapter3 import agrees


@pytest.fixture(scope="module")
def t51():
    return chapter5.table5_1()


@pytest.fixture(scope="module")
def t52():
    return chapter5.table5_2()


def test_table_5_1_sensitivities(t51):
    # thesis Table 5.1: three decimals (dF_x/dE to the text's three significant digits, 3.46E-05)
    for key in ("F_x", "P_y"):
        for name, printed in zip(t51["columns"], thesis.TABLE_5_1[key]["sensitivity"]):
            if printed is None:           # lost in the thesis' text
                continue
            value = t51[key]["sensitivity"][name]
            if name == "E" and key == "F_x":
                assert value == pytest.approx(printed, abs=0.005e-05)
            else:
                assert agrees(value, printed, 3), (key, name, value, printed)


#: the sigmas the thesis states for the PRBM of Section 5.3 (those of Table 3.1): lengths 0.1 um,
#: thickness w 0.06 um, in-plane width h 0.05 um, E 7143 MPa; gamma and K_Theta exact
STATED_SIGMA = {"r1": 0.1, "L2": 0.1, "r3": 0.1, "L4": 0.1, "a3": 0.1, "b3": 0.1, "w2": 0.06, "h2": 0.05,
                "w4": 0.06, "h4": 0.05, "E": 7143.0, "gamma": 0.0, "Ktheta": 0.0}


def _shares_from_the_printed_table():
    """The percent variance of F_x by (4.19)-(4.20) from Table 5.1's printed sensitivities and the stated
    sigmas, and the largest change the printed rounding (half a unit of the third decimal; E's third
    significant digit) can make in each share: a derivation that uses no mechtol code."""
    printed = dict(zip(thesis.TABLE_5_1_COLUMNS, thesis.TABLE_5_1["F_x"]["sensitivity"]))
    half = {n: (0.005e-05 if n == "E" else 0.0005) for n in printed}

    def shares(S):
        parts = {n: (S[n] * STATED_SIGMA[n]) ** 2 for n in S}
        return {n: 100 * v / sum(parts.values()) for n, v in parts.items()}

    central = shares(printed)
    spread = {n: 0.0 for n in printed}
    for m in printed:
        for sign in (1, -1):
            moved = shares({**printed, m: printed[m] + sign * half[m]})
            for n in printed:
                spread[n] += abs(moved[n] - central[n]) / 2
    return central, spread, printed


def test_table_5_1_percent_variance(t51):
    # the shares that follow from the stated sigmas, derived independently from the printed Table 5.1
    # (within what its rounding allows): r1 takes 0.40 %, not the thesis' 7.4 % (DESIGN.md)
    pv = t51["F_x"]["percent_variance"]
    central, spread, _ = _shares_from_the_printed_table()
    for name, share in central.items():
        if pv[name] is not None:
            assert pv[name] == pytest.approx(share, abs=spread[name] + 1e-9), name
    assert pv["r1"] == pytest.approx(0.40, abs=0.005)          # the regression pin of the README's number
    # the thesis' other shares are the stated sigmas' scaled by (1 - 7.4 %) once r1 takes 7.4 %
    for name, printed in zip(t51["columns"], thesis.TABLE_5_1["F_x"]["percent_variance"]):
        if printed is None or name == "r1" or printed == 0.0:
            continue
        # the thesis' one decimal carries +-0.05 points
        assert pv[name] * (1 - 0.074 + pv["r1"] / 100) == pytest.approx(printed, abs=0.06), name


def test_the_sigma_of_r1_that_the_thesis_share_needs(t51):
    # 7.4 % = (S_r1 s)^2 / ((S_r1 s)^2 + rest), solved for s with the printed sensitivities
    central, spread, printed = _shares_from_the_printed_table()
    rest = sum((printed[n] * STATED_SIGMA[n]) ** 2 for n in printed if n != "r1")
    needed = (0.074 / (1 - 0.074) * rest) ** 0.5 / abs(printed["r1"])
    # the printed -0.217 carries +-0.0005: 0.23 % of s; rest's rounding less
    assert t51["sigma_r1_for_thesis_share"] == pytest.approx(needed, rel=4e-3)
    assert 0.44 < needed < 0.46


def test_table_5_2_dlm_column(t52):
    # thesis Table 5.2, DLM: two decimals (E to three significant digits)
    for key in ("F_x", "P_y", "theta3"):
        for k, name in enumerate(t52["rows"]):
            value, printed = t52[key]["dlm"][name], thesis.TABLE_5_2[key]["dlm"][k]
            if name == "E" and key == "F_x":
                assert value == pytest.approx(printed, abs=0.005e-05)
            else:
                assert agrees(value, printed, 2), (key, name, value, printed)


def test_table_5_2_fe_reproduces_the_thesis_fea(t52):
    # thesis Table 5.2, FEA (ANSYS, 50 nonlinear beam elements per flexure): mechtol's corotational
    # FE model of Appendix B gives the same numbers to the printed two decimals
    for key in ("F_x", "P_y", "theta3"):
        for k, name in enumerate(t52["rows"]):
            value, printed = t52[key]["fea_exact"][name], thesis.TABLE_5_2[key]["fea"][k]
            if name == "E" and key == "F_x":
                assert value == pytest.approx(printed, abs=0.005e-05)
            else:
                assert agrees(value, printed, 2), (key, name, value, printed)


def test_exact_fe_sensitivities_against_central_differences(t52):
    for key in ("F_x", "P_y", "theta3"):
        for name in t52["rows"]:
            exact, fine = t52[key]["fea_exact"][name], t52[key]["fea_central_fine"][name]
            # steps of 0.001 um: truncation ~1e-7 relative; round-off ~1e-11/0.002 absolute
            assert exact == pytest.approx(fine, rel=1e-5, abs=2e-5), (key, name)


def test_fe_against_prbm_cross_section_and_modulus(t52):
    # thesis Section 5.4.2: the PRBM sensitivities to w, h and E are within a few percent of the FEA
    f = t52["F_x"]
    for name in ("w2", "h2", "w4", "h4", "E"):
        assert f["fea_exact"][name] == pytest.approx(f["dlm"][name], rel=0.03)


def test_prescribing_x_closes_part_of_the_gap(t52):
    f = t52["F_x"]
    for name in ("L2", "L4"):
        closed = (f["dlm_px_prescribed"][name] - f["dlm"][name]) / (f["fea_exact"][name] - f["dlm"][name])
        assert 0.4 < closed < 0.8


def test_the_two_prbm_files_agree(problems):
    a = tomllib.loads((problems / "parallel_compliant.toml").read_text())
    b = tomllib.loads((problems / "parallel_compliant_px.toml").read_text())
    assert a["parameters"] == b["parameters"] and a["loop"] == b["loop"] and a["outputs"] == b["outputs"]
    assert a["inputs"] == b["inputs"]
    assert {k: v for k, v in b["equations"].items() if k != "px"} == a["equations"]
    assert {k: v for k, v in a["derived"].items() if k != "theta2"} == b["derived"]
    assert {k: v for k, v in b["unknowns"].items() if k != "theta2"} == a["unknowns"]
