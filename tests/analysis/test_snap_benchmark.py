"""A published bistable benchmark for the path through a snap (issue 41): Qiu, Lang & Slocum's curved beam.

J. Qiu, J. H. Lang and A. H. Slocum, "A curved-beam bistable mechanism", J. Microelectromech. Syst. 13(2),
137-146 (2004). A clamped-clamped beam of span l fabricated in the shape of its first buckling mode,
w0(x) = (h/2)(1 - cos(2 pi x / l)), pushed at its centre by a force f; in-plane thickness t_q, Q = h/t_q.
Normalised: F = f l^3 / (E I h), Delta = d / h. With the second (antisymmetric) mode constrained, as
their twin beam joined at its centre, and the beam expanded in its buckling modes 1 and 3 (the others
neglected), they find

- the first kind of solution, the cubic F1 = (3 pi^4 Q^2 / 2) Delta (Delta - r1)(Delta - r2),
  r1,2 = 3/2 -+ sqrt(1/4 - 4 / (3 Q^2))   (their eq. (36));
- the third kind, where mode 3 joins at the axial load of mode 3's buckling, the straight line
  F3 = 8 pi^4 - 6 pi^4 Delta, zero at Delta = 4/3   (their eq. (39)).

The beam goes up F1 until it meets F3 (the snap), down F3, and back onto F1 near Delta = r2, its
second stable position (F1's largest root).

Here the half beam (0 <= x <= l/2) as a [frame] in a generated problem file, the apex guided (held from
moving across and from turning: the symmetric modes only, the second mode suppressed as by the twin
beam), driven down by d; its force is half the beam's. Q = 6 (h = 12 um, t_q = 2 um, l = 1000 um).

Tolerances, from the paper's approximation: where the force is zero (the line's zero, the second stable
position) the neglected modes carry no load, so the paper's values hold to its shallow-arch theory: 2e-3
(mechtol's are 6e-4 and 1e-4 from them at 40 elements, about 3e-4 and 8e-5 at 80). Where it is not, the
truncation to modes 1 and 3 leaves out the flexibility of modes 5, 9, ... (the ones a central load
excites): the line's slope is 8 % steeper in the converged frame (40 and 80 elements agree to 0.2 %),
the snap force 2.6 % and the least force 1.1 % off the paper's; compared within 5 %.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import mechtol
from mechtol.analysis import path as P

L, H, TQ, T, E = 1000.0, 12.0, 2.0, 25.0, 169000.0     # um, um, um, um, MPa
Q = H / TQ
PI4 = math.pi ** 4


def qiu_text(n=40, span=2.2):
    """The half beam: n straight elements between nodes on the cosine, the apex guided and driven."""
    xs = np.linspace(0.0, L / 2, n + 1)
    ys = H / 2 * (1 - np.cos(2 * np.pi * xs / L))
    nodes = "\n".join(f"n{k} = [{float(x)!r}, {float(y)!r}]" for k, (x, y) in enumerate(zip(xs, ys)))
    beams = "\n".join(f's{k} = {{ from = "n{k}", to = "n{k + 1}", E = "E", w = "w", t = "t", elements = 1 }}'
                      for k in range(n))
    return f'''
[problem]
name = "Qiu, Lang and Slocum's curved beam (half, apex guided)"
length_unit = "um"
[parameters]
w = {{ nominal = {TQ}, tol = 0.01, unit = "um" }}
t = {{ nominal = {T}, unit = "um" }}
E = {{ nominal = {E}, unit = "MPa" }}
[inputs]
d = {{ value = 0.0, unit = "um", sweep = [0.0, {span * H}, 45] }}
[frame]
force_unit = "uN"
[frame.nodes]
{nodes}
[frame.beams]
{beams}
[frame.supports]
n0 = "fixed"
n{n} = {{ ux = 0, uy = "-d", rz = 0 }}
[outputs]
F = {{ expr = "-n{n}.Ry", unit = "uN" }}
[path]
force = "F"
'''


def paper():
    """The paper's values at Q: the snap where F1 meets F3, the least force where F3 meets F1 again, F3's
    zero and F1's largest root."""
    s = math.sqrt(0.25 - 4 / (3 * Q ** 2))
    r1, r2 = 1.5 - s, 1.5 + s

    def gap(D):
        return 1.5 * PI4 * Q ** 2 * D * (D - r1) * (D - r2) - (8 * PI4 - 6 * PI4 * D)
    top = brentq(gap, 1e-9, 0.5)
    bottom = brentq(gap, 1.5, r2)
    return {"F_snap": 8 * PI4 - 6 * PI4 * top, "F_min": 8 * PI4 - 6 * PI4 * bottom, "zero": 4 / 3, "d_stable2": r2}


@pytest.fixture(scope="module")
def path():
    return P.snap_path(mechtol.loads(qiu_text()))


def normalised(force):
    """f l^3 / (E I h) of the whole beam, from the half beam's force."""
    return 2 * force * L ** 3 / (E * T * TQ ** 3 / 12 * H)


def test_snap_through_mode_three(path):
    # the twin beam's snap: a bifurcation into mode 3 (one mode: the half model has no mirror twin), the
    # followed path rejoining F1 at another bifurcation; bistable
    first = path.transitions[0]
    assert first.kind == "bifurcation" and first.multiplicity == 1
    assert path.bistable
    # the critical mode is the third buckling mode, 1 - cos(4 pi x / l) on the half beam (its transverse
    # components, the nodes' uy, against it: the FE's buckling mode on a curved beam is the straight
    # beam's to the arch's shallowness)
    c = path.model.compiled
    uy = np.array([first.mode[c.unknown_names.index(f"v_n{k}")] for k in range(1, 40)])
    x = np.linspace(0.0, L / 2, 41)[1:-1]
    w3 = 1 - np.cos(4 * np.pi * x / L)
    assert abs(uy @ w3) / (np.linalg.norm(uy) * np.linalg.norm(w3)) > 0.99


@pytest.mark.parametrize("name, rel", [("zero", 2e-3), ("d_stable2", 2e-3), ("F_snap", 0.05), ("F_min", 0.05)])
def test_against_qiu_lang_slocum(path, name, rel):
    ref = paper()[name]
    if name == "zero":
        # the followed path's force through zero on its negative-stiffness stretch (F3's zero)
        d, F, _ = path.followed_curve()
        k = int(np.flatnonzero((F[:-1] > 0) & (F[1:] <= 0))[0])
        # located on the followed path itself (its states solved between the two traced ones around it)
        mine = brentq(lambda v: path.solution(v).outputs["F"], d[k], d[k + 1], xtol=1e-10) / H
    elif name.startswith("F"):
        mine = normalised(path.quantities[name].value)
    else:
        mine = path.quantities[name].value / H
    assert mine == pytest.approx(ref, rel=rel)
