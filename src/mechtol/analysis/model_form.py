"""Model-form robustness: how much of an output's uncertainty the model's own constants carry.

Thesis recommendation 4: the sensitivity of a pseudo-rigid-body result to the characteristic
radius factor gamma and the stiffness coefficient K_Theta indicates how robust the model is.
A problem declares the model constants it doubts, each with bounds (``[model_form] gamma =
[0.817, 0.877]``: the spread of gamma(n) over the loads its segments see, say); they stay exact
for every manufacturing analysis, and this module sets their effect beside the manufacturing
variation, apart from it:

- the DLM sensitivity of each output to each constant;
- the model-form band, sum_p |S_p| (hi_p - lo_p) / 2, about the output at the declared values
  (the worst case over the bounds, to first order), and its sigma if the constant were uniform
  on its bounds, |S_p| (hi_p - lo_p) / sqrt(12) summed in quadrature;
- the manufacturing sigma (the RSS of the toleranced parameters) and the ratio of the two: above
  1 the model, not the fab, dominates the output's uncertainty.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("spring")
>>> _ = m.parameter("k", 2.0); _ = m.parameter("x", 1.0, tol=0.03)
>>> _ = m.model_form("k", 1.8, 2.2)
>>> _ = m.output("F", "k*x")
>>> r = model_form(mechtol.sensitivity(mechtol.solve(m)), m.model_forms)
>>> round(float(r.band[0]), 12), round(float(r.fab_sigma[0]), 12)    # 1 x 0.2, 2 x 0.01
(0.2, 0.02)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from ..tables import summarized
from .dlm import Sensitivity

__all__ = ["ModelForm", "model_form"]


@summarized
@dataclass(frozen=True)
class ModelForm:
    """The model constants' effect on each output, beside the manufacturing variation (declared units).

    Attributes
    ----------
    output_names, constants : tuple of str
    bounds : dict
        constant -> (lo, hi).
    sensitivity : ndarray, shape (n_outputs, n_constants)
    band : ndarray
        sum_p |S_p| (hi_p - lo_p) / 2: the first-order worst case over the bounds.
    sigma : ndarray
        The spread if each constant were uniform on its bounds.
    fab_sigma : ndarray
        The RSS sigma of the toleranced parameters.
    """

    output_names: tuple
    constants: tuple
    bounds: dict
    sensitivity: np.ndarray
    band: np.ndarray
    sigma: np.ndarray
    fab_sigma: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """sigma / fab_sigma: above 1 the model's constants dominate the output's uncertainty."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.fab_sigma > 0, self.sigma / self.fab_sigma, np.inf)


def model_form(sensitivity: Sensitivity, bounds: Mapping[str, tuple[float, float]]) -> ModelForm:
    """The model-form band and sigma of every output from the constants' ``bounds``."""
    names = tuple(bounds)
    cols = [sensitivity.parameter_names.index(n) for n in names]
    S = sensitivity.S[:, cols]
    width = np.array([hi - lo for lo, hi in bounds.values()], dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        band = np.abs(S) @ (width / 2)
        sigma = np.sqrt((S**2) @ (width / math.sqrt(12)) ** 2)
        widest = names[int(np.argmax(np.abs(S).max(axis=0) * width))] if names else None
    if not (np.all(np.isfinite(band)) and np.all(np.isfinite(sigma))):
        raise ProblemError(f"the model-form band is not a finite number: bounds {bounds[widest]} are too wide "
                           "for an output's sensitivity", table="model_form", key=widest)
    return ModelForm(sensitivity.output_names, names, dict(bounds), S, band, sigma, sensitivity.rss)
