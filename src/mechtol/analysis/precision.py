"""How precise a Monte Carlo is, and how many samples a precision needs.

Cvetko, Chase and Magleby ("New metrics for evaluating Monte Carlo tolerance analysis of
assemblies", ASME IMECE 1998) ask of every Monte Carlo tolerance analysis the error, due to its
sample size, of the mean, the variance, the skewness, the kurtosis and the predicted rejects,
from algebraic expressions that need no second run. mechtol gives them as confidence intervals
(large-sample, at ``confidence``; z its two-sided normal quantile), for N solved samples:

- mean: m -+ z s / sqrt(N);
- standard deviation: s -+ z s sqrt((b2 - 1) / 4N), b2 the sample kurtosis (the delta method on
  Var(s^2) = sigma^4 (b2 - 1) / N; s / sqrt(2N) for a normal output, where b2 = 3);
- skewness and kurtosis: -+ z SES, -+ z SEK, the standard errors of a normal sample's
  (SES = sqrt(6N(N-1) / ((N-2)(N+1)(N+3))), SEK = 2 SES sqrt((N^2-1) / ((N-3)(N+5))));
- a reject fraction: the Wilson interval (:func:`mechtol.model.distributions.wilson`).

and the samples needed for a relative precision r (the half-width over the estimate):

- the mean to r standard deviations: N = (z / r)^2;
- the standard deviation to r of itself: N = z^2 (b2 - 1) / (4 r^2);
- a reject fraction p to r of itself: N = z^2 (1 - p) / (p r^2).

These assume independent samples; for Latin hypercube or Sobol designs (``--sampling``) they are
conservative, since stratification only shrinks the errors.

Examples
--------
>>> needed_for_std(0.01, kurtosis=3.0)           # a normal output's sigma to 1 %, 95 %
19208
>>> needed_for_fraction(0.1, 1e-3)               # 1000 ppm rejects to 10 %
383762
"""

from __future__ import annotations

import math

from ..model.distributions import normal_quantile

__all__ = ["intervals", "needed_for_mean", "needed_for_std", "needed_for_fraction", "skewness_se", "kurtosis_se"]


def _z(confidence: float) -> float:
    return normal_quantile(0.5 + confidence / 2)


def skewness_se(n: int) -> float:
    """The standard error of a normal sample's skewness."""
    return math.sqrt(6.0 * n * (n - 1) / ((n - 2) * (n + 1) * (n + 3))) if n > 2 else math.inf


def kurtosis_se(n: int) -> float:
    """The standard error of a normal sample's kurtosis."""
    return 2 * skewness_se(n) * math.sqrt((n * n - 1) / ((n - 3) * (n + 5))) if n > 3 else math.inf


def intervals(mc, confidence: float = 0.95) -> dict:
    """{output: {"mean": [lo, hi], "std": [..], "skewness": [..], "kurtosis": [..], "assumed": [...]}}
    of a :class:`~mechtol.analysis.montecarlo.MonteCarlo` (declared units).

    The std's interval needs the kurtosis, and the skewness is the centre of its own: where the
    run has none (or it is not finite: an output that does not vary), a normal output's (3, 0) is
    taken and ``assumed`` says so.
    """
    n, z = mc.solved, _z(confidence)
    out = {}
    for k, o in enumerate(mc.output_names):
        m, s = float(mc.mean[k]), float(mc.std[k])
        b2 = float(mc.kurtosis[k]) if mc.kurtosis is not None else math.nan
        g1 = float(mc.skewness[k]) if mc.skewness is not None else math.nan
        assumed = []
        if not math.isfinite(b2):
            b2 = 3.0
            assumed.append("kurtosis 3 (a normal output's): the samples give none")
        if not math.isfinite(g1):
            g1 = 0.0
            assumed.append("skewness 0 (a normal output's): the samples give none")
        hm = z * s / math.sqrt(n) if n else math.inf
        hs = z * s * math.sqrt(max(b2 - 1.0, 0.0) / (4.0 * n)) if n else math.inf
        out[o] = {"mean": [m - hm, m + hm], "std": [s - hs, s + hs],
                  "skewness": [g1 - z * skewness_se(n), g1 + z * skewness_se(n)],
                  "kurtosis": [b2 - z * kurtosis_se(n), b2 + z * kurtosis_se(n)], "assumed": assumed}
    return out


def needed_for_mean(r: float, confidence: float = 0.95) -> int:
    """Samples for the mean to within r standard deviations."""
    return math.ceil((_z(confidence) / r) ** 2)


def needed_for_std(r: float, kurtosis: float = 3.0, confidence: float = 0.95) -> int:
    """Samples for the standard deviation to within r of itself (kurtosis b2: 3 for a normal output)."""
    return math.ceil(_z(confidence) ** 2 * max(kurtosis - 1.0, 0.0) / (4.0 * r * r))


def needed_for_fraction(r: float, p: float, confidence: float = 0.95) -> int | None:
    """Samples for a fraction p (a reject rate) to within r of itself; None for p = 0."""
    if not p > 0:
        return None
    return math.ceil(_z(confidence) ** 2 * (1.0 - p) / (p * r * r))

