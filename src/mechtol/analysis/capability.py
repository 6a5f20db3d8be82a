"""Process capability of the outputs with specification limits, and a four-moment fitted tail.

For an output with limits LSL, USL, mean mu and standard deviation sigma:

    Cp  = (USL - LSL) / (6 sigma)              Cpk = min(USL - mu, mu - LSL) / (3 sigma)

(a one-sided spec has no Cp; Cpk takes the side it has). Pp and Ppk are the percentile
(ISO 22514-2, Clements) forms, which a non-normal output needs: with X_l, X_50, X_u its 0.135 %,
50 % and 99.865 % quantiles,

    Pp  = (USL - LSL) / (X_u - X_l)            Ppk = min((USL - X_50)/(X_u - X_50), (X_50 - LSL)/(X_50 - X_l))

which are Cp and Cpk for a normal output. Each is given by three methods: the first-order
(DLM) normal model, the second-order moments (:mod:`mechtol.analysis.moments`, normal with their mean
and sigma: they give no skewness or kurtosis, so their Pp, Ppk are their Cp, Cpk), and Monte Carlo (its sample mean and sigma, and its sample quantiles), with the
Monte Carlo Cp and Cpk's 95 % intervals (Bissell, 1990: Cp's from chi-square, Cpk -+ z
sqrt(1/(9N) + Cpk^2/(2(N-1)))).

The fitted tail: a Johnson distribution matched to the Monte Carlo mean, sigma, skewness and
kurtosis (SU above the lognormal line of the skewness-kurtosis plane, SB below it; the normal
where both are the normal's to the sampling error), from scipy.stats, whose tails give the
reject rate beside the four estimates of :func:`mechtol.analysis.reliability.rejects`. A four-moment fit
says more of the tails than a normal one when the output is skewed, and less than the samples
themselves do: far beyond the data it is an extrapolation.

scipy.stats (half a second of import) is imported when a fit is asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.distributions import Z_95
from ..tables import summarized
from .precision import kurtosis_se, skewness_se

__all__ = ["Capability", "indices", "capability", "johnson_fit", "QUANTILES"]

#: the quantiles of the percentile method: 0.135 %, 50 %, 99.865 % (-+3 sigma of a normal): scipy.special's
#: ndtr(-3) and ndtr(3), written out so that importing this module does not import scipy.special (0.3 s of
#: every command's start); tests/analysis/test_capability.py checks them against it, to the bit
QUANTILES = (0.0013498980316300933, 0.5, 0.9986501019683699)


def _cpk(mean, sd, lsl, usl):
    sides = [(usl - mean) / (3 * sd)] if usl is not None else []
    sides += [(mean - lsl) / (3 * sd)] if lsl is not None else []
    return min(sides)


def indices(lsl, usl, mean: float, sd: float, quantiles=None) -> dict:
    """{"cp", "cpk", "pp", "ppk"} from a mean and sigma, and (for Pp, Ppk) the 0.135, 50 and
    99.865 % quantiles (default: the normal's, mean + (-3, 0, 3) sigma)."""
    if not sd > 0:
        return {"cp": None, "cpk": None, "pp": None, "ppk": None}
    lo, mid, hi = quantiles if quantiles is not None else (mean - 3 * sd, mean, mean + 3 * sd)
    cp = (usl - lsl) / (6 * sd) if lsl is not None and usl is not None else None
    pp = (usl - lsl) / (hi - lo) if lsl is not None and usl is not None else None
    sides = [(usl - mid) / (hi - mid)] if usl is not None else []
    sides += [(mid - lsl) / (mid - lo)] if lsl is not None else []
    return {"cp": cp, "cpk": _cpk(mean, sd, lsl, usl), "pp": pp, "ppk": min(sides)}


@summarized
@dataclass(frozen=True)
class Capability:
    """One output's capability: the first-order Cp, Cpk, Pp, Ppk at the top, each method's in
    ``methods``, the Monte Carlo skewness and kurtosis, and the Johnson fit (``fitted``)."""

    output: str
    lsl: float | None
    usl: float | None
    cp: float | None
    cpk: float | None
    pp: float | None
    ppk: float | None
    skewness: float | None = None
    kurtosis: float | None = None
    methods: dict = field(default_factory=dict)
    fitted: dict | None = None


def _bissell(cp, cpk, n, z=Z_95):
    """95 % intervals of a sample's Cp (chi-square) and Cpk (Bissell's normal approximation)."""
    out = {}
    if cp is not None:
        from scipy.stats import chi2       # scipy.stats only when capability is asked for
        out["cp_ci"] = [cp * math.sqrt(chi2.ppf(0.025, n - 1) / (n - 1)), cp * math.sqrt(chi2.ppf(0.975, n - 1) / (n - 1))]
    if cpk is not None:
        h = z * math.sqrt(1 / (9 * n) + cpk * cpk / (2 * (n - 1)))
        out["cpk_ci"] = [cpk - h, cpk + h]
    return out


def johnson_fit(mean: float, sd: float, skewness: float, kurtosis: float, n: int | None = None):
    """A scipy.stats Johnson distribution (frozen) with these four moments, and its family name
    ("johnson_su", "johnson_sb", or "normal" when the skewness and kurtosis are the normal's
    within two of their standard errors for n samples); None when no Johnson curve has them."""
    from scipy import optimize, stats      # scipy.stats only when a fit is asked for

    if n is not None and abs(skewness) < 2 * skewness_se(n) and abs(kurtosis - 3) < 2 * kurtosis_se(n):
        return stats.norm(mean, sd), "normal"
    if kurtosis <= skewness**2 + 1:         # below the bound every distribution obeys
        return None, None
    # the lognormal line: w = exp(delta^-2) with skewness^2 = (w - 1)(w + 2)^2
    w = optimize.brentq(lambda w: (w - 1) * (w + 2) ** 2 - skewness**2, 1.0, 1e6) if skewness else 1.0
    lognormal = w**4 + 2 * w**3 + 3 * w**2 - 3
    if abs(kurtosis - lognormal) < 1e-3 * lognormal and skewness:    # on the line: the lognormal (SL) itself
        s_ln = math.sqrt(math.log(w))
        scale = sd / math.sqrt(w * (w - 1))
        shape = math.copysign(1.0, skewness)
        return _reflected(stats.lognorm(s_ln, scale=scale), mean - shape * scale * math.sqrt(w), shape), "lognormal"
    family = "johnson_su" if kurtosis > lognormal else "johnson_sb"

    def misfit(p):
        _, _, s, k = _johnson_moments(family, p[0], math.exp(p[1]))
        return [s - skewness, k - kurtosis]

    # started from the best of a coarse grid of (gamma, log delta), then refined
    with np.errstate(all="ignore"):
        grid = [(a, lb) for a in np.linspace(-8, 8, 33) for lb in np.linspace(-2.5, 2.5, 21)]
        costs = [np.sum(np.square(misfit(p))) for p in grid]
    best = None
    for k in np.argsort(np.nan_to_num(costs, nan=np.inf))[:3]:
        with np.errstate(all="ignore"):
            fit = optimize.least_squares(misfit, grid[k], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if np.all(np.isfinite(fit.fun)) and (best is None or fit.cost < best.cost):
            best = fit
    if best is None or max(abs(v) for v in best.fun) > 1e-6:
        return None, None
    a, b = best.x[0], math.exp(best.x[1])
    m, v, _, _ = _johnson_moments(family, a, b)
    scale = sd / math.sqrt(v)
    dist = stats.johnsonsu if family == "johnson_su" else stats.johnsonsb
    return dist(a, b, loc=mean - scale * m, scale=scale), family


class _reflected:
    """A frozen scipy distribution shifted by ``loc`` and, for ``sign`` -1, mirrored: X = loc + sign Y."""

    def __init__(self, frozen, loc, sign):
        self.frozen, self.loc, self.sign = frozen, loc, sign

    def cdf(self, x):
        y = (np.asarray(x) - self.loc) * self.sign
        return self.frozen.cdf(y) if self.sign > 0 else self.frozen.sf(y)

    def sf(self, x):
        y = (np.asarray(x) - self.loc) * self.sign
        return self.frozen.sf(y) if self.sign > 0 else self.frozen.cdf(y)

    def ppf(self, q):
        q = np.asarray(q)
        return self.loc + self.sign * (self.frozen.ppf(q) if self.sign > 0 else self.frozen.ppf(1 - q))

    def pdf(self, x):
        return self.frozen.pdf((np.asarray(x) - self.loc) * self.sign)


#: Gauss-Hermite (probabilists') nodes and weights for the moments of a Johnson curve, E[g(Z)]
_NODES, _WEIGHTS = np.polynomial.hermite_e.hermegauss(120)
_WEIGHTS = _WEIGHTS / _WEIGHTS.sum()


def _johnson_moments(family: str, a: float, b: float) -> tuple[float, float, float, float]:
    """Mean, variance, skewness and kurtosis of scipy's standard Johnson SU or SB (a = gamma,
    b = delta): X = sinh((Z - a)/b), or X = 1/(1 + exp(-(Z - a)/b)), Z standard normal."""
    from scipy import special
    t = (_NODES - a) / b
    x = np.sinh(t) if family == "johnson_su" else special.expit(t)
    m = _WEIGHTS @ x
    d = x - m
    v = _WEIGHTS @ d**2
    return float(m), float(v), float(_WEIGHTS @ d**3 / v**1.5), float(_WEIGHTS @ d**4 / v**2)


def _fitted(lsl, usl, mc, k):
    frozen, family = johnson_fit(float(mc.mean[k]), float(mc.std[k]), float(mc.skewness[k]),
                                 float(mc.kurtosis[k]), mc.solved)
    if frozen is None:
        return {"family": None, "why": "no Johnson curve has these moments"}
    p = (float(frozen.cdf(lsl)) if lsl is not None else 0.0) + (float(frozen.sf(usl)) if usl is not None else 0.0)
    q = [float(frozen.ppf(x)) for x in QUANTILES]
    # "_curve": the fitted distribution itself (scipy's, frozen), for a figure; not in the record
    return {"family": family, "ppm": 1e6 * p, **indices(lsl, usl, float(mc.mean[k]), float(mc.std[k]), q),
            "_curve": frozen}


def capability(solution, outputs, *, sensitivity=None, second=None, mc=None) -> dict[str, Capability]:
    """The capability of each output with spec limits (``outputs``: Output declarations) by
    every method given: ``sensitivity`` (first order), ``second`` (second-order moments), ``mc``
    (a Monte Carlo that kept its samples, for the quantiles)."""
    c = solution.compiled
    out = {}
    for o in outputs:
        k = c.index("outputs", o.name)
        y0 = float(solution.y[k] / c.y_scale[k])
        methods = {}
        first = indices(o.lsl, o.usl, y0, float(sensitivity.rss[k])) if sensitivity is not None else None
        if first is not None:
            methods["first_order"] = {"mean": y0, "std": float(sensitivity.rss[k]), **first}
        if second is not None:
            methods["second_order"] = {"mean": float(second.mean[k]), "std": float(second.std[k]),
                                       **indices(o.lsl, o.usl, float(second.mean[k]), float(second.std[k]))}
        fitted = skew = kurt = None
        if mc is not None and mc.solved > 3:
            q = [float(v) for v in np.quantile(mc.values[:, k], QUANTILES)] if mc.values is not None else None
            ind = indices(o.lsl, o.usl, float(mc.mean[k]), float(mc.std[k]), q)
            if q is None:
                ind["pp"] = ind["ppk"] = None
            methods["monte_carlo"] = {"mean": float(mc.mean[k]), "std": float(mc.std[k]), **ind,
                                      **_bissell(ind["cp"], ind["cpk"], mc.solved)}
            skew, kurt = float(mc.skewness[k]), float(mc.kurtosis[k])
            fitted = _fitted(o.lsl, o.usl, mc, k)
        top = first or {"cp": None, "cpk": None, "pp": None, "ppk": None}
        out[o.name] = Capability(o.name, o.lsl, o.usl, top["cp"], top["cpk"], top["pp"], top["ppk"], skew, kurt,
                                 methods, fitted)
    return out
