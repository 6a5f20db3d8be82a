"""``mechtol sensitivity``: DLM sensitivities, worst case, RSS, covariance, contributions."""

from __future__ import annotations

from ..analysis.dlm import sensitivity
from ..present.records import sensitivity_record, solution_record
from ..present.render import sensitivity_text
from ._common import add_problem_arguments, emit, load_problem, position


def add_parser(sub):
    p = sub.add_parser(
        "sensitivity", help="DLM sensitivities and first-order stack-ups at one position",
        description="Solve the nominal position, then the Direct Linearization Method: "
                    "S = C - D B^-1 A (dOutput/dParameter, declared units, every parameter), the "
                    "worst-case half-width sum |S| tol, the RSS standard deviation, the output "
                    "covariance and the percent variance contribution of each toleranced parameter.")
    add_problem_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args)
    sol, _ = position(model, at)
    sens = sensitivity(sol)
    record = {**solution_record(sol), **sensitivity_record(sens, model.offset_of)}
    return emit(args, model, record, sensitivity_text)
