"""The mechanism drawn at a solved position (mechtol.present.drawing; `mechtol solve --draw`)."""

import subprocess
import sys

import numpy as np
import pytest

import mechtol
from mechtol.errors import ArgumentError
from mechtol.present import drawing, plots


def _bars(fig):
    """Each line of the drawing's first axes as its list of (x, y) points."""
    return [np.column_stack(line.get_data()) for line in fig.axes[0].get_lines()]


def test_a_joints_file_is_drawn_where_the_vector_loops_put_its_joints(problems):
    # the same mechanism twice (issue 26): fourbar_fig41_joints.toml by its joints, fourbar_fig41.toml by
    # its loops. At theta6 = 200 deg, far from the drawing's 120, the joints drawn must be where the loop
    # file's solution puts them, from its own vectors: A = r2 @ theta2, B = A + r3 @ theta3,
    # C = O6 + r6 @ theta6, D = r8 @ theta2 (the frame's origin at O2 in both files; 1e-9 cm: two solves)
    loops = mechtol.solve(mechtol.load(problems / "fourbar_fig41.toml"), at={"theta6": 200})
    p = loops.model.parameters
    u = {k: np.radians(v) for k, v in loops.unknowns.items()}

    def polar(r, angle):
        return np.array([r * np.cos(angle), r * np.sin(angle)])

    A = polar(p["r2"].nominal, u["theta2"])
    expected = {"O2": np.zeros(2), "O4": np.array([p["r1"].nominal, 0.0]), "O6": np.array([-p["r5"].nominal, 0.0]),
                "A": A, "B": A + polar(p["r3"].nominal, u["theta3"]),
                "C": np.array([-p["r5"].nominal, 0.0]) + polar(p["r6"].nominal, np.radians(200)),
                "D": polar(p["r8"].nominal, u["theta2"]), "P": np.array([loops.outputs["P.x"], loops.outputs["P.y"]])}
    joints = mechtol.solve(mechtol.load(problems / "fourbar_fig41_joints.toml"), at={"theta6": 200})
    at = drawing.joint_positions(joints)
    assert set(at) == set(expected)
    for name, xy in expected.items():
        assert np.allclose(at[name], xy, atol=1e-9), name
    fig = drawing.mechanism(joints)
    try:
        lines = _bars(fig)
        # every moving binary link a bar between its two joints (rocker O4-B, crank O6-C, link7 C-D)
        for a, b in (("O4", "B"), ("O6", "C"), ("C", "D")):
            assert any(len(line) == 2 and {tuple(np.round(pt, 9)) for pt in line}
                       == {tuple(np.round(expected[a], 9)), tuple(np.round(expected[b], 9))} for line in lines), (a, b)
        texts = {t.get_text() for t in fig.axes[0].texts}
        assert {"O2", "O4", "O6", "A", "B", "C", "D", "P"} <= texts           # every joint named
        assert {"crank", "link7", "link2", "coupler", "rocker"} <= texts     # and every moving link
        assert "theta6 = 200 deg" in fig.axes[0].get_title().replace("\n", " ")
    finally:
        plots.close(fig)


def test_a_slider_is_drawn_on_its_guide(problems):
    # slider_crank_joints.toml: the block slides along 0 deg through S (its [joints] angle): the guide a
    # dashed line through S along it, the slider a square at S
    sol = mechtol.solve(mechtol.load(problems / "slider_crank_joints.toml"), at={"theta2": 150})
    S = np.array(drawing.joint_positions(sol)["S"])
    fig = drawing.mechanism(sol)
    try:
        dashed = [np.column_stack(line.get_data()) for line in fig.axes[0].get_lines() if line.get_linestyle() == "--"]
        assert len(dashed) == 1
        a, b = dashed[0]
        assert np.allclose((a + b) / 2, S) and abs(a[1] - b[1]) < 1e-12 and b[0] > a[0]
        squares = [line for line in fig.axes[0].get_lines() if line.get_marker() == "s"]
        assert len(squares) == 1 and np.allclose(np.column_stack(squares[0].get_data())[0], S)
    finally:
        plots.close(fig)


def test_vector_loops_are_drawn_one_panel_each_and_closed(problems):
    # a loop file does not say where its loops sit against each other: one panel per loop, each the loop's
    # vectors end to end from the origin, which at a solved position comes back to the origin (1e-12 cm)
    sol = mechtol.solve(mechtol.load(problems / "fourbar_fig41.toml"), at={"theta6": 300})
    fig = drawing.mechanism(sol)
    try:
        panels = [ax for ax in fig.axes if ax.get_visible()]
        assert [ax.get_title() for ax in panels] == ["loop crank, from the origin", "loop main, from the origin"]
        for ax, n in zip(panels, (4, 4)):
            chain = np.column_stack(ax.get_lines()[0].get_data())
            assert len(chain) == n + 1 and np.allclose(chain[-1], chain[0], atol=1e-12)
        assert {"r2", "r3", "r4", "r1"} <= {t.get_text() for t in panels[1].texts}
        # P is reached along the main loop's first vector (r2 @ theta2): drawn in that panel, where it is
        assert "P" in {t.get_text() for t in panels[1].texts} and "P" not in {t.get_text() for t in panels[0].texts}
    finally:
        plots.close(fig)


def test_a_frame_is_drawn_undeformed_and_deformed(problems):
    sol = mechtol.solve(mechtol.load(problems / "fixed_guided.toml"))
    fig = drawing.mechanism(sol)
    try:
        initial, moved, _ = sol.model.frame.nodes_xy(sol)
        drawn = np.concatenate([np.column_stack(line.get_data()) for line in fig.axes[0].get_lines()])
        assert not np.allclose(initial, moved)                  # the frame has moved: two shapes to tell apart
        for nodes in (initial, moved):                         # every node of both shapes is on the drawing
            assert np.min(np.linalg.norm(drawn[None, :, :] - nodes[:, None, :], axis=2), axis=1).max() < 1e-9
    finally:
        plots.close(fig)


def test_a_frame_compiled_twice_is_drawn_from_each_solution_s_own_graph(problems):
    # a model's copy shares its frame: the copy's compile builds the frame's graph again with the
    # copy's symbols, and the first solution's nodes must still come from the first graph
    model = mechtol.load(problems / "fixed_guided.toml")
    first = mechtol.solve(model)
    second = mechtol.solve(model.copy())
    assert second.model.frame is first.model.frame and second.compiled is not first.compiled
    a, b = (s.model.frame.nodes_xy(s) for s in (first, second))
    for one, other in zip(a[:2], b[:2]):
        assert np.allclose(one, other, rtol=0, atol=1e-12)     # the same frame, solved the same


@pytest.mark.parametrize("name, words", [("ishigami.toml", "an explicit formula"), ("stewart.toml", "spatial loops")])
def test_nothing_to_draw_is_said(problems, name, words):
    sol = mechtol.solve(mechtol.load(problems / name))
    with pytest.raises(ArgumentError, match=f"nothing to draw: the problem is {words}"):
        drawing.mechanism(sol)


def test_solve_draws_on_the_command_line(problems, tmp_path):
    out = tmp_path / "mechanism.png"
    run = subprocess.run([sys.executable, "-m", "mechtol", "solve", str(problems / "slider_crank_joints.toml"),
                          "--draw", str(out)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == f"wrote {out}\n"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "B.x" in run.stdout                                  # the position printed as without --draw
    refused = subprocess.run([sys.executable, "-m", "mechtol", "solve", str(problems / "ishigami.toml"),
                              "--draw", str(tmp_path / "no.png")], capture_output=True, text=True)
    assert refused.returncode == 2 and refused.stdout == "" and not (tmp_path / "no.png").exists()
    assert refused.stderr.splitlines() == ["mechtol: error: Ishigami function: nothing to draw: the problem is an "
                                           "explicit formula, with no loops, joints or frame"]
