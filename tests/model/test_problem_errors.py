"""Bad problem files: one test per kind of fault, each with the message it must give.

Every message names the file and the table/key; undeclared names get a hint.
"""

import textwrap

import pytest

from mechtol import load, loads
from mechtol.errors import ProblemError

GOOD = """
[problem]
name = "slider"

[parameters]
r2 = { nominal = 1.0, tol = 0.01 }
r3 = 3.0

[inputs]
theta2 = { value = 60, unit = "deg", sweep = [0, 360, 10] }

[unknowns]
theta3 = { guess = -15, unit = "deg" }
x = 3.0

[[loop]]
name = "main"
vectors = ["r2 @ theta2", "r3 @ theta3", "-x @ 0"]

[outputs]
x = "x"
"""


def error(text, source="bad.toml"):
    with pytest.raises(ProblemError) as err:
        loads(textwrap.dedent(text), source=source)
    return str(err.value)


def edited(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


def test_the_good_file_loads():
    model = loads(GOOD)
    assert model.compiled.unknown_names == ("theta3", "x")


@pytest.mark.parametrize("text, expected", [
    # TOML syntax: line and column
    (edited('r3 = 3.0', 'r3 = = 3.0'), ["bad.toml", "not valid TOML", "line 7"]),
    # unknown table, with a hint
    (GOOD + "\n[paramters]\nq = 1\n", ["bad.toml", "unknown table [paramters]", "did you mean 'parameters'"]),
    # unknown key in an entry
    (edited('tol = 0.01', 'tol = 0.01, sgima = 0.1'),
     ["[parameters] r2.sgima", "unknown key 'sgima'", "did you mean 'sigma'"]),
    (edited('name = "slider"', 'name = "slider"\nauthor = "me"'), ["[problem] author", "unknown key"]),
    (edited('name = "main"', 'name = "main"\nvector = []'), ["[loop] main.vector", "unknown key"]),
    # missing values
    (edited('r2 = { nominal = 1.0, tol = 0.01 }', 'r2 = { tol = 0.01 }'), ["[parameters] r2", "missing 'nominal'"]),
    (edited('x = 3.0\n', 'x = { unit = "deg" }\n'), ["[unknowns] x", "missing 'guess'"]),
    # tolerances
    (edited('tol = 0.01', 'tol = -0.01'), ["[parameters] r2", "tol must be positive"]),
    (edited('tol = 0.01', 'tol = 0'), ["[parameters] r2", "tol must be positive"]),
    (edited('tol = 0.01', 'sigma = 0'), ["[parameters] r2", "sigma must be positive"]),
    (edited('tol = 0.01', 'tol = 0.01, sigma = 0.02'), ["[parameters] r2", "exceeds tol"]),
    (edited('tol = 0.01', 'tol = 0.01, sigma = 0.002, distribution = "uniform"'),
     ["[parameters] r2", "disagree", "uniform"]),
    (edited('tol = 0.01', 'tol = 0.01, distribution = "gaussian"'), ["[parameters] r2", "unknown distribution"]),
    # non-finite and non-numeric values
    (edited('nominal = 1.0', 'nominal = nan'), ["[parameters] r2", "finite"]),
    (edited('tol = 0.01', 'tol = inf'), ["[parameters] r2", "finite"]),
    (edited('r3 = 3.0', 'r3 = "3.0"'), ["[parameters] r3", "put expressions in [derived]"]),
    (edited('r3 = 3.0', 'r3 = true'), ["[parameters] r3", "must be a number"]),
    # names
    (edited('"r3 @ theta3"', '"r33 @ theta3"'), ["[loop] main.vectors[1]", "undeclared name 'r33'", "did you mean 'r3'"]),
    (edited('x = "x"', 'x = "xx + 1"'), ["[outputs] x", "undeclared name 'xx'", "did you mean 'x'"]),
    (edited('x = 3.0\n', 'x = 3.0\nr3 = 1.0\n'), ["[unknowns] r3", "declared twice", "[parameters]"]),
    (edited('r3 = 3.0', 'r3 = 3.0\nsin = 1.0'), ["[parameters] sin", "reserved"]),
    (edited('r3 = 3.0', 'r3 = 3.0\n"2a" = 1.0'), ["[parameters] 2a", "not a valid name"]),
    # expressions that are not arithmetic
    (edited('x = "x"', 'x = "x.real"'), ["[outputs] x", "attribute access"]),
    (edited('x = "x"', 'x = "__import__(\'os\')"'), ["[outputs] x", "not a function"]),
    (edited('x = "x"', 'x = "x / 0"'), ["[outputs] x", "division by zero"]),
    # the system
    (edited('x = 3.0\n', 'x = 3.0\ny = 1.0\n'),
     ["not square", "2 equations (main.x, main.y) for 3 unknowns (theta3, x, y)"]),
    (edited('"r3 @ theta3", "-x @ 0"]', '"r3 @ theta3", "-x @ 0"]\n[equations]\nextra = "r2 - 1"'),
     ["not square", "3 equations"]),
    (edited('["r2 @ theta2", "r3 @ theta3", "-x @ 0"]', '["r2 @ theta2"]'), ["[loop] main", "at least two vectors"]),
    (edited('"-x @ 0"', '"-r3 @ 0"'), ["[unknowns] x", "appears in no equation"]),
    # derived cycles
    (edited('[outputs]', '[derived]\na = "b + 1"\nb = "2*a"\n\n[outputs]'), ["[derived]", "depend on themselves", "a -> b -> a"]),
    # sweeps
    (edited('sweep = [0, 360, 10]', 'sweep = [0, 360, 1]'), ["[inputs] theta2", "count must be an integer >= 2"]),
    (edited('sweep = [0, 360, 10]', 'sweep = [0, 360, 10.5]'), ["[inputs] theta2", "count must be an integer"]),
    (edited('sweep = [0, 360, 10]', 'sweep = [0, 360]'), ["[inputs] theta2", "[start, stop, count]"]),
    (edited('sweep = [0, 360, 10]', 'sweep = [5, 5, 10]'), ["[inputs] theta2", "start and stop"]),
    # units
    (edited('unit = "deg", sweep', 'unit = "degrees", sweep'), ["[inputs] theta2", "write unit = \"deg\""]),
    # outputs
    (edited('x = "x"', 'x = { expr = "x", vector = ["x @ 0"] }'), ["[outputs] x", "exactly one"]),
    (edited('x = "x"', 'x = { unit = "mm" }'), ["[outputs] x", "exactly one"]),
])
def test_bad_file(text, expected):
    message = error(text)
    for fragment in expected:
        assert fragment in message, message
    assert message.startswith("bad.toml"), message
    assert "\n" not in message


def test_missing_file(tmp_path):
    with pytest.raises(ProblemError, match="cannot read the problem file"):
        load(tmp_path / "nope.toml")


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"[problem]\nname = \"caf\xe9\"\n")
    with pytest.raises(ProblemError, match="not UTF-8"):
        load(path)


def test_file_name_in_message(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text(edited('"r3 @ theta3"', '"r33 @ theta3"'))
    with pytest.raises(ProblemError) as err:
        load(path)
    assert str(err.value).startswith(str(path))


def test_explicit_problem_without_unknowns_is_valid():
    # Chapter 3: an explicit formula is a problem with no unknowns and no loops
    model = loads("""
        [parameters]
        E = { nominal = 162000, sigma = 7143 }
        w = { nominal = 3.5, sigma = 0.06 }
        [outputs]
        k = "E*w"
    """.replace("        ", ""))
    assert model.compiled.unknown_names == ()
