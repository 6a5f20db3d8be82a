"""``mechtol solve``: the nominal position of a mechanism."""

from __future__ import annotations

from ..present.records import solution_record
from ..present.render import solution_text
from ._common import add_problem_arguments, emit, load_problem, position


def add_parser(sub):
    p = sub.add_parser("solve", help="solve the nominal position (unknowns and outputs)",
                       description="Solve h(X, U; q) = 0 at the nominal parameters and print the "
                                   "unknowns and outputs, in their declared units.")
    add_problem_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args, outputs=False)
    sol, _ = position(model, at)
    record = solution_record(sol)
    return emit(args, model, record, solution_text)
