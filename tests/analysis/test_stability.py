"""The stability of equilibria and where it changes along a path (issue 41, its first part)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.stability import stability, stability_changes
from mechtol.errors import ArgumentError

E, W, T, L = 169000.0, 2.0, 10.0, 200.0
I, A = T * W**3 / 12, W * T
EULER = 4 * math.pi**2 * E * I / L**2                 # clamped at both ends, sway prevented


def column(elements: int) -> mechtol.Model:
    return mechtol.loads(f'''
[problem]
length_unit = "um"
[parameters]
L = {L}
[inputs]
u = {{ value = 0.0, unit = "um", sweep = [0.0, 0.2, 5] }}
[frame]
force_unit = "uN"
[frame.nodes]
root = [0, 0]
tip = ["L", 0]
[frame.beams]
column = {{ from = "root", to = "tip", E = {E}, w = {W}, t = {T}, elements = {elements} }}
[frame.supports]
root = "fixed"
tip = {{ ux = "-u", uy = 0, rz = 0 }}
''')


def test_a_clamped_column_loses_its_stability_at_the_euler_load():
    # the straight column pushed along its axis: the first negative eigenvalue appears where the axial
    # force EA u / L reaches the shortened column's Euler load 4 pi^2 E I / (L - u)^2 (its strain there,
    # 3.3e-4, raises 4 pi^2 E I / L^2 by 0.066 %). A corotational mesh (its geometric stiffness the
    # chord's) converges to it as about 1/n^2: found 0.79 %, 0.17 %, 0.019 %, -0.014 % at 20 ... 160
    # elements; within 0.05 % from 80. The second change, 1 -> 2, is the antisymmetric mode's,
    # 8.18 pi^2 E I / L^2
    errors = []
    for n in (20, 40, 80, 160):
        changes = stability_changes(mechtol.sweep(column(n)))
        assert [(ch.before, ch.after) for ch in changes][:1] == [(0, 1)]
        assert changes[0].tolerance <= 1e-10 * 0.2
        u = changes[0].value
        errors.append(E * A * u / L / (4 * math.pi**2 * E * I / (L - u) ** 2) - 1)
        if n == 40:
            assert E * A * changes[1].value / L / (8.183 * math.pi**2 * E * I / L**2) == pytest.approx(1.0, abs=0.02)
    assert errors[0] > errors[1] > errors[2] and abs(errors[2]) < 5e-4 and abs(errors[3]) < 5e-4


def test_the_critical_mode_is_the_clamped_columns_first_buckling_mode():
    # at the change, the transverse displacements of the mode follow 1 - cos(2 pi x / L) (fixed-fixed):
    # a correlation above 0.999
    model = column(40)
    change = stability_changes(mechtol.sweep(model))[0]
    names = model.compiled.unknown_names[:model.compiled.n_positions]
    v = [(k, name) for k, name in enumerate(names) if name.startswith("v_")]
    x = np.array([int(name.rsplit("_", 1)[1]) / 40 * L for _, name in v])
    shape = 1 - np.cos(2 * math.pi * x / L)
    mode = np.array([change.mode[k] for k, _ in v])
    assert abs(np.corrcoef(mode, shape)[0, 1]) > 0.999


def test_a_flexure_and_a_rigid_shuttle_stay_stable(problems):
    # the fixed-guided flexure over its stroke (no change), and the force gauge's 12 beams on a rigid
    # shuttle (its 33 constraint multipliers taken out of the count: Haynsworth's inertia)
    assert stability_changes(mechtol.sweep(mechtol.load(problems / "fixed_guided.toml"))) == []
    gauge = mechtol.solve(mechtol.load(problems / "force_gauge_frame.toml"))
    assert stability(gauge).stable


def test_a_linkage_has_no_stiffness_to_count(fig41):
    with pytest.raises(ArgumentError, match="beam frame's tangent stiffness"):
        stability(mechtol.solve(fig41))
