"""The options of every CasADi solver mechtol builds, rootfinders and IPOPT, and the one way IPOPT is called.

One place, so that a tolerance is changed once. Each set is merged as
``{**BASE, **specific}``; every solver's own success test is mechtol's, not the
solver's (see :mod:`mechtol.solver.newton` and the status checks of the IPOPT callers).

Rootfinders (CasADi ``newton`` and ``fast_newton``):

- ``NEWTON``: the nominal solve, from the guesses (:func:`mechtol.solver.newton.newton`)
- ``CORRECTOR``: a continuation step, from a tangent prediction: few iterations suffice, and a
  step that needs more is better halved
- ``BATCH_NEWTON``: the batched solves of vertices and Monte Carlo (code-generated)

IPOPT (``casadi.nlpsol``), silent and with its status checked by every caller:

- ``IPOPT_SILENT``: no output: the base of every set below
- ``WORST_CASE``: the optimisation worst case (:mod:`mechtol.analysis.worstcase`)
- ``FORM``: the most probable point (:mod:`mechtol.analysis.reliability`), to a tight tolerance
- ``ALLOCATION``: tolerance allocation (:mod:`mechtol.analysis.allocation`)
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import interrupts_kept

__all__ = ["QUIET", "NEWTON", "CORRECTOR", "BATCH_NEWTON", "IPOPT_SILENT", "WORST_CASE", "FORM", "ALLOCATION",
           "DESIGN", "ipopt", "cache_dir"]


def cache_dir() -> Path:
    """Where what is computed once is kept, the compiled batch solvers (:mod:`mechtol.solver.batch`) and
    the fits of measurements (:mod:`mechtol.model.fits`): $MECHTOL_CACHE_DIR, else $XDG_CACHE_HOME/mechtol,
    else ~/.cache/mechtol. Anything in it may be deleted: it is computed again when next needed."""
    if os.environ.get("MECHTOL_CACHE_DIR"):
        return Path(os.environ["MECHTOL_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mechtol"

#: a NaN or an infinity met during a solve is mechtol's to report (it checks every result): CasADi
#: prints nothing of its own
QUIET = {"show_eval_warnings": False}
NEWTON = {**QUIET, "abstol": 1e-13, "abstolStep": 1e-14, "max_iter": 60, "line_search": True, "error_on_fail": False}
CORRECTOR = {**NEWTON, "max_iter": 12}
BATCH_NEWTON = {"abstol": 1e-14, "abstolStep": 1e-15, "max_iter": 30, "error_on_fail": False}

IPOPT_SILENT = {**QUIET, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0}
WORST_CASE = {**IPOPT_SILENT, "ipopt.tol": 1e-10, "ipopt.max_iter": 500}
FORM = {**IPOPT_SILENT, "ipopt.tol": 1e-12, "ipopt.max_iter": 500}
ALLOCATION = {**IPOPT_SILENT, "ipopt.tol": 1e-12, "ipopt.max_iter": 3000}
#: the design NLP (mechtol.analysis.design): its path constraints are distances squared, held tightly
DESIGN = {**IPOPT_SILENT, "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 3000}


def ipopt(solver, **arguments) -> tuple[dict, str]:
    """Call an IPOPT ``casadi.nlpsol`` and return ``(solution, return_status)``; Ctrl-C stays an interrupt.

    CasADi's IPOPT interface catches the KeyboardInterrupt that a Ctrl-C raises inside its callbacks
    and returns the status ``NonIpopt_Exception_Thrown``: a caller that tries the next start would
    swallow the user's interrupt. The solve runs within :func:`mechtol.errors.interrupts_kept`, which
    raises it again once IPOPT has returned.
    """
    with interrupts_kept():
        solution = solver(**arguments)
    return solution, solver.stats()["return_status"]
