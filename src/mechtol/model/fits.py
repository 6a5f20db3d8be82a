"""Distributions fitted to measurements: a parameter's variation as the shop measured it.

A parameter may name a column of measured values (``data = "measurements.csv", column = "w"``).
:func:`fit` fits the candidate families by maximum likelihood (scipy.stats): ``normal``,
``lognormal`` (its location at 0), ``weibull`` (three parameters), ``johnson_su``, ``johnson_sb``,
and, from :data:`EMPIRICAL_FROM` rows, the ``empirical`` distribution of the data. It ranks them by
Akaike's information criterion (AIC = 2k - 2 ln L), prefers the normal where it is within
:data:`PARSIMONY` of the best (the data cannot tell them apart), and keeps the first in that order
that an Anderson-Darling goodness-of-fit test does not reject at 5 %, its p-value from
scipy.stats.goodness_of_fit (a parametric bootstrap that refits each sample, so it allows for the
estimated parameters). The :class:`Fit` says what it chose and why. A large column (from
:data:`POLISH_FROM` rows) is fitted by scipy on a seeded random sample of it and polished on every row
with the log-likelihood's exact gradient (10^6 rows in seconds); the test runs on :data:`GOF_ROWS`.

A fitted parameter's mean is the fit's (a shift from the nominal value, as ``shift`` is), its sigma
the fit's, and its tolerance, for the methods that need one (the DLM worst case, vertices,
allocation), the entry's ``tol`` or 3 sigma of the fit. The quantile maps X = F^-1(Phi(z)) of the
families are closed forms, in numpy and in CasADi (FORM differentiates them); the empirical
distribution has none that is smooth, so it serves sampling only, and it has no tail beyond the
data. Several parameters from one file carry the data's rank correlation into the Gaussian copula
(:func:`copula_correlation`: Spearman's rho to the normal copula's by 2 sin(pi rho / 6)).

Examples
--------
>>> import numpy as np
>>> x = 2.0 + 0.02 * np.random.default_rng(1).standard_normal(200)
>>> f = fit(x, "w")
>>> f.family, round(f.std, 4)
('normal', 0.0185)
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
from dataclasses import asdict, dataclass, replace

import casadi
import numpy as np

from ..solver_options import cache_dir
from ..errors import ProblemError, checked_number, located
from .declarations import Parameter, unit_scale

__all__ = ["Fit", "fit", "fit_cached", "fitted_parameter", "FAMILIES", "read_columns", "numeric_column",
           "copula_correlation", "bootstrap",
           "MIN_ROWS", "EMPIRICAL_FROM", "POLISH_FROM", "GOF_ROWS"]

#: the fitted families, in the order they are preferred at equal merit
FAMILIES = ("normal", "lognormal", "weibull", "johnson_su", "johnson_sb", "empirical")
#: fewer measurements than this are refused: no distribution can be told from them
MIN_ROWS = 10
#: the empirical distribution is a candidate from this many measurements on
EMPIRICAL_FROM = 500
#: an AIC within this of the best cannot be told from it: the normal is kept there
PARSIMONY = 2.0
#: the goodness-of-fit test's level and its Monte Carlo refits
ALPHA = 0.05
GOF_SAMPLES = 99
#: the version of the fitting rules: a cached fit made under other rules is made again
RULES = 2

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Fit:
    """A distribution fitted to ``n`` measurements (declared units).

    ``params`` are scipy.stats' (shapes, loc, scale; the empirical distribution's sorted data);
    ``mean``, ``std``, ``skewness``, ``kurtosis`` (excess) the fitted distribution's; ``criteria``
    each candidate's AIC (None where its fit failed); ``p_value`` the chosen family's goodness of
    fit (None for the empirical distribution, which is the data); ``reason`` the choice in words;
    ``factor`` scales the spread about the mean (an allocated tolerance, :meth:`scaled`).
    """

    family: str
    params: tuple
    n: int
    mean: float
    std: float
    skewness: float
    kurtosis: float
    criteria: dict
    p_value: float | None
    reason: str
    source: str = ""
    factor: float = 1.0

    @property
    def smooth(self) -> bool:
        """A quantile that can be differentiated (all but the empirical distribution)."""
        return self.family != "empirical"

    def scaled(self, factor: float) -> Fit:
        """The same shape with its spread about the mean scaled by ``factor``."""
        return replace(self, std=self.std * factor, factor=self.factor * factor)

    def quantile(self, z):
        """X = F^-1(Phi(z)) for standard normal z (numpy)."""
        z = np.asarray(z, dtype=float)
        return self.mean + self.factor * (_quantile(self.family, self.params, z, _NP) - self.mean)

    def quantile_sx(self, z):
        """X = F^-1(Phi(z)) as a CasADi expression (FORM: differentiable). The empirical distribution
        has no smooth quantile: a ProblemError says so."""
        if not self.smooth:
            raise ProblemError(f"{self.source or 'this parameter'} follows the empirical distribution of its "
                               "measurements, which has no smooth quantile for FORM or importance sampling: fit "
                               "a family to it (family = \"johnson_su\", say)")
        return self.mean + self.factor * (_quantile(self.family, self.params, z, _SX) - self.mean)

    def pdf(self, x):
        """The fitted density at x (None for the empirical distribution: it is the data)."""
        if not self.smooth:
            return None
        dist, _ = _scipy(self.family)
        x = self.mean + (np.asarray(x, dtype=float) - self.mean) / self.factor
        return dist.pdf(x, *self.params) / self.factor

    @property
    def third_moment(self) -> float:
        return self.skewness * self.std**3

    @property
    def fourth_moment(self) -> float:
        return (self.kurtosis + 3.0) * self.std**4


def _upper(z):
    """The standard normal's upper tail, 1 - Phi(z)."""
    from scipy import special
    return special.ndtr(-z)


_NP = {"exp": np.exp, "log": np.log, "sinh": np.sinh, "upper": _upper,
       "power": np.power}
_SX = {"exp": casadi.exp, "log": casadi.log, "sinh": casadi.sinh,
       "upper": lambda z: 0.5 * (1.0 - casadi.erf(z / math.sqrt(2.0))), "power": lambda a, b: a**b}


def _quantile(family, params, z, ops):
    from scipy import special
    if family == "normal":
        loc, scale = params
        return loc + scale * z
    if family == "lognormal":
        s, loc, scale = params
        return loc + scale * ops["exp"](s * z)
    if family == "weibull":
        c, loc, scale = params
        return loc + scale * ops["power"](-ops["log"](ops["upper"](z)), 1.0 / c)
    if family == "johnson_su":
        a, b, loc, scale = params
        return loc + scale * ops["sinh"]((z - a) / b)
    if family == "johnson_sb":
        a, b, loc, scale = params
        return loc + scale / (1.0 + ops["exp"](-(z - a) / b))
    if family == "empirical":
        data = np.asarray(params)
        n = len(data)
        # plotting positions (i + 1/2) / n: no value beyond the smallest and largest measured
        return np.interp(special.ndtr(z), (np.arange(n) + 0.5) / n, data)
    raise ProblemError(f"unknown family {family!r} (one of: {', '.join(FAMILIES)})")


def _scipy(family):
    from scipy import stats      # ~1 s to import: only where something is fitted

    return {"normal": (stats.norm, {}), "lognormal": (stats.lognorm, {"floc": 0.0}),
            "weibull": (stats.weibull_min, {}), "johnson_su": (stats.johnsonsu, {}),
            "johnson_sb": (stats.johnsonsb, {})}[family]


def _mle(family, x, seed=0):
    """(params, AIC) of one family, or None where it cannot be fitted."""
    dist, fixed = _scipy(family)
    try:
        with np.errstate(all="ignore"):
            params = _polished(family, x, seed) if family in _GRADIENTS and len(x) >= POLISH_FROM else None
            if params is None:
                params = tuple(float(v) for v in dist.fit(x, **fixed))
            loglike = float(np.sum(dist.logpdf(x, *params)))
    except (ValueError, RuntimeError, FloatingPointError):
        return None
    if not math.isfinite(loglike):
        return None
    try:                         # a degenerate optimum (a Johnson SB with enormous shapes) has no moments
        moments = _moments(family, params, x)
    except (ValueError, OverflowError):
        return None
    if not all(math.isfinite(v) for v in moments) or not moments[1] > 0:
        return None
    k = len(params) - len(fixed)
    return params, 2 * k - 2 * loglike


#: from this many measurements on, a family's maximum likelihood starts from scipy's fit to a seeded
#: random POLISH_FROM of them and is polished on all of them by L-BFGS-B with the log-likelihood's
#: exact gradient (``_GRADIENTS``). scipy's Nelder-Mead on every row took 4-13 s per family on
#: 10^6 rows; the polish takes a few dozen passes over the data and ends at the same optimum or a
#: better one (the suite holds it to scipy's on 10^5 rows). The likelihood the AIC is made of is
#: scipy's, at the polished parameters.
POLISH_FROM = 20_000
#: the polish's most iterations: where a family's likelihood keeps rising towards a limit it never
#: reaches (a Johnson SB whose support grows without end on unbounded data), its AIC is that of the
#: parameters reached, as it is where scipy's Nelder-Mead stops at its own limit
MAX_POLISH = 300
#: the polish stops where an iteration raises the log-likelihood of all the rows by less than about this
#: (its objective is the mean over the rows, of order 1 on standardized data): a thousandth of what
#: the AIC is printed to. A tolerance 10^4 times looser stopped 28 short on 10^6 normal rows.
POLISH_GAIN = 1e-7
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def _jsu(p, y):
    """Mean negative log-likelihood of a Johnson SU and its gradient in p = (a, log b, loc, log scale)."""
    a, lb, loc, ls = p
    b, scale = math.exp(lb), math.exp(ls)
    z = (y - loc) / scale
    q2 = 1.0 + z * z
    s = np.arcsinh(z)
    r = a + b * s
    ll = lb - ls - _HALF_LOG_2PI - 0.5 * np.log(q2) - 0.5 * r * r
    dz = -z / q2 - r * b / np.sqrt(q2)               # d ll / dz
    grad = (-r, 1.0 - r * b * s, -dz / scale, -1.0 - z * dz)
    return -float(np.mean(ll)), -np.array([np.mean(g) for g in grad])


def _jsb(p, y):
    """The same for a Johnson SB in p = (a, log b, lo, hi), its support (lo, hi) = (loc, loc + scale)."""
    a, lb, lo, hi = p
    b, scale = math.exp(lb), hi - lo
    below, above = y - lo, hi - y
    lbelow, labove = np.log(below), np.log(above)
    r = a + b * (lbelow - labove)
    ll = lb + math.log(scale) - _HALF_LOG_2PI - lbelow - labove - 0.5 * r * r
    grad = (-r, 1.0 - r * b * (lbelow - labove), (1.0 + r * b) / below - 1.0 / scale,
            1.0 / scale - (1.0 - r * b) / above)
    return -float(np.mean(ll)), -np.array([np.mean(g) for g in grad])


def _weibull(p, y):
    """The same for a three-parameter Weibull in p = (log c, loc, log scale)."""
    lc, loc, ls = p
    c, scale = math.exp(lc), math.exp(ls)
    z = (y - loc) / scale
    t = np.log(z)
    zc = np.exp(c * t)
    ll = lc - ls + (c - 1.0) * t - zc
    grad = (1.0 + c * t * (1.0 - zc), ((c - 1.0) - c * zc) / (-scale * z), c * (zc - 1.0))
    return -float(np.mean(ll)), -np.array([np.mean(g) for g in grad])


#: per family: (mean negative log-likelihood and its gradient, scipy's parameters -> p, p -> scipy's)
_GRADIENTS = {
    "johnson_su": (_jsu, lambda a, b, loc, s: (a, math.log(b), loc, math.log(s)),
                   lambda a, lb, loc, ls: (a, math.exp(lb), loc, math.exp(ls))),
    "johnson_sb": (_jsb, lambda a, b, loc, s: (a, math.log(b), loc, loc + s),
                   lambda a, lb, lo, hi: (a, math.exp(lb), lo, hi - lo)),
    "weibull": (_weibull, lambda c, loc, s: (math.log(c), loc, math.log(s)),
                lambda lc, loc, ls: (math.exp(lc), loc, math.exp(ls))),
}


def _polished(family, x, seed):
    """scipy's parameters of ``family`` for all of ``x``: fitted to a random POLISH_FROM of them and
    polished on all (POLISH_FROM); None where the start cannot be fitted or the polish fails."""
    from scipy import optimize

    dist, fixed = _scipy(family)
    sample = np.random.default_rng(np.random.SeedSequence((seed, 3))).choice(x, POLISH_FROM, replace=False)
    start = tuple(float(v) for v in dist.fit(sample, **fixed))
    # on standardized data (shapes unchanged; loc and scale in units of the data's sigma)
    m, s = float(np.mean(x)), float(np.std(x))
    y = (x - m) / s
    nll, to_p, from_p = _GRADIENTS[family]
    *shapes, loc, scale = start
    p0 = list(to_p(*shapes, (loc - m) / s, scale / s))
    gap = 1e-9                          # a support's end stays this far outside the data (sigmas)
    lo_, hi_ = float(y.min()), float(y.max())
    bounds = [(None, None)] * len(p0)
    if family == "weibull":             # the support starts at loc, below every measurement
        p0[1] = min(p0[1], lo_ - 0.01)
        bounds[1] = (None, lo_ - gap)
    if family == "johnson_sb":          # the support (lo, hi) holds every measurement
        p0[2], p0[3] = min(p0[2], lo_ - 0.01), max(p0[3], hi_ + 0.01)
        bounds[2], bounds[3] = (None, lo_ - gap), (hi_ + gap, None)
    starts = [p0]
    if family == "johnson_su":
        # a Johnson SU's skewness has the sign of -a, and the two signs meet only at its normal limit
        # (b -> inf): a start with the sample's sign cannot cross to the other, which all the data may
        # prefer (a nearly symmetric column). The start mirrored about the data's mean is polished too.
        starts.append([-p0[0], p0[1], -p0[2], p0[3]])
    best = None
    for p in starts:
        res = optimize.minimize(nll, p, args=(y,), jac=True, method="L-BFGS-B", bounds=bounds,
                                options={"maxiter": MAX_POLISH, "ftol": POLISH_GAIN / len(y), "gtol": 1e-10})
        if not np.all(np.isfinite(res.x)) or not math.isfinite(res.fun) or res.fun > nll(p, y)[0]:
            logger.debug("a %s polish failed (%s)", family, res.message)
        elif best is None or res.fun < best.fun:
            best = res
    if best is None:
        return None
    res = best
    *shapes, loc, scale = from_p(*res.x)
    return (*shapes, m + s * loc, s * scale)


#: the most measurements the Anderson-Darling test is run on: a larger column is tested on a seeded
#: random sample of this many (the parametric bootstrap refits each of its samples, which on 10^6 rows
#: took a minute; and on so many rows the test finds every family wanting for deviations of no
#: consequence to a tolerance)
GOF_ROWS = 2000


def _on(n: int) -> str:
    """How many rows the test was run on, where not all of them."""
    return f" (on a random {GOF_ROWS:,} of the {n:,} measurements)" if n > GOF_ROWS else ""


def _p_value(family, params, x, seed) -> float:
    from scipy import stats

    if len(x) > GOF_ROWS:
        x = np.random.default_rng(np.random.SeedSequence((seed, 2))).choice(x, GOF_ROWS, replace=False)
    dist, fixed = _scipy(family)
    known = {"loc": 0.0} if "floc" in fixed else {}
    # each bootstrap sample's fit starts from this one's: the same answer, found sooner
    names = [*(dist.shapes.split(", ") if dist.shapes else []), "loc", "scale"]
    guessed = {n: v for n, v in zip(names, params) if n not in known}
    with np.errstate(all="ignore"):
        res = stats.goodness_of_fit(dist, x, known_params=known, guessed_params=guessed, statistic="ad",
                                    n_mc_samples=GOF_SAMPLES, rng=np.random.default_rng(seed))
    return float(res.pvalue)


def _moments(family, params, x):
    if family == "empirical":
        m, s = float(np.mean(x)), float(np.std(x, ddof=1))
        d = (x - m) / s
        return m, s, float(np.mean(d**3)), float(np.mean(d**4) - 3.0)
    dist, _ = _scipy(family)
    with np.errstate(all="ignore"):
        m, v, sk, ku = (float(a) for a in dist.stats(*params, moments="mvsk"))
    return m, math.sqrt(v), sk, ku


def fit(values, name: str = "", *, family: str | None = None, seed: int = 0, test: bool = True) -> Fit:
    """The distribution of ``values`` (module docstring); ``family`` fixes the family instead of choosing
    (``test``: with its goodness-of-fit test; a bootstrap's refits leave it out).

    Raises
    ------
    ProblemError
        Fewer than :data:`MIN_ROWS` values, a value that is not a finite number, a constant column,
        an unknown family, or one that cannot be fitted to these values.
    """
    x = _checked(values, name)
    n = len(x)
    if family is not None and family not in FAMILIES:
        raise ProblemError(f"unknown family {family!r} (one of: {', '.join(FAMILIES)})")
    names = [family] if family is not None else [f for f in FAMILIES if f != "empirical" or n >= EMPIRICAL_FROM]
    criteria, fits = {}, {}
    for f in names:
        if f == "empirical":
            criteria[f] = None
            continue
        got = _mle(f, x, seed)
        criteria[f] = None if got is None else got[1]
        if got is not None:
            fits[f] = got[0]
    if family is not None:
        if family == "empirical":
            return _empirical(x, name, criteria, f"empirical: asked for ({n} measurements)")
        if family not in fits:
            raise ProblemError(f"{name}: the {family} family cannot be fitted to these {n} values")
        m, s, sk, ku = _moments(family, fits[family], x)
        p = _p_value(family, fits[family], x, seed) if test else None
        tested = f"; Anderson-Darling p = {p:.2f} with its parameters estimated{_on(n)}" if test else ""
        return Fit(family, fits[family], n, m, s, sk, ku, criteria, p, f"{family}: asked for{tested}", name)
    if not fits:
        raise ProblemError(f"{name}: no family could be fitted to these {n} values (each fit failed)")
    ranked = sorted(fits, key=lambda f: criteria[f])
    if "normal" in fits and criteria["normal"] - criteria[ranked[0]] < PARSIMONY:
        ranked.remove("normal")
        ranked.insert(0, "normal")
    why = ", ".join(f"{f} {criteria[f]:.1f}" for f in sorted(fits, key=lambda f: criteria[f]))
    rejected = []
    for f in ranked:
        p = _p_value(f, fits[f], x, seed)
        if p >= ALPHA:
            m, s, sk, ku = _moments(f, fits[f], x)
            lead = ("by AIC" if f == sorted(fits, key=lambda g: criteria[g])[0] else
                    f"within {PARSIMONY:g} of the best AIC, the simplest" if f == "normal" else "by AIC")
            extra = f"; rejected first: {', '.join(rejected)}" if rejected else ""
            return Fit(f, fits[f], n, m, s, sk, ku, criteria, p,
                       f"{f} {lead} (AIC: {why}); Anderson-Darling p = {p:.2f} with its parameters "
                       f"estimated{_on(n)}{extra}", name)
        rejected.append(f"{f} (p = {p:.2f})")
    if n >= EMPIRICAL_FROM:
        return _empirical(x, name, criteria, f"empirical: every family is rejected at {ALPHA:g} "
                                             f"({', '.join(rejected)}); {n} measurements")
    f = ranked[0]
    m, s, sk, ku = _moments(f, fits[f], x)
    return Fit(f, fits[f], n, m, s, sk, ku, criteria, None,
               f"{f} by AIC (AIC: {why}), though every family is rejected at {ALPHA:g} ({', '.join(rejected)}) "
               f"and {n} measurements are too few for the empirical distribution (from {EMPIRICAL_FROM})", name)


def fit_cached(values, name: str = "", *, family: str | None = None, seed: int = 0) -> Fit:
    """:func:`fit`, kept in the cache (:func:`~mechtol.solver_options.cache_dir`) under the values, the family asked for, the
    seed and the fitting rules: a problem loaded again does not fit again (the choice takes seconds)."""
    x = _checked(values, name)
    import scipy

    # ("entry 2": entries of the form before their key and checksum are never looked for)
    key = hashlib.sha256(json.dumps([RULES, scipy.__version__, family, seed, "entry 2"]).encode()
                         + x.tobytes()).hexdigest()
    path = cache_dir() / "fits" / f"{key}.json"
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError):
        text = None
    if text is not None:
        # an entry holds its key (the values' own hash: another column's fit, copied here, has another)
        # and the checksum of the fit it stores (an edited entry does not match it): either way refitted
        try:
            entry = json.loads(text)
            body = json.dumps(entry["fit"])          # json keeps the order: the text written, again
            if entry["key"] != key or entry["sha256"] != hashlib.sha256(body.encode()).hexdigest():
                raise ValueError("its key or checksum does not match")
            stored = dict(entry["fit"])
            stored["params"] = tuple(stored["params"])
            return replace(Fit(**stored), source=name)
        except (ValueError, TypeError, KeyError) as err:
            logger.warning("the cached fit %s is not the fit of these values (%s): refitted", path, err)
    result = fit(x, name, family=family, seed=seed)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        # in the fit's own order (a fit read back must be the fit computed, its dicts' order too)
        body = json.dumps(asdict(result))
        tmp.write_text(json.dumps({"key": key, "sha256": hashlib.sha256(body.encode()).hexdigest(),
                                   "fit": json.loads(body)}))
        os.replace(tmp, path)
    except OSError as err:       # a cache that cannot be written costs time, not correctness
        logger.debug("fit not cached: %s", err)
    finally:
        if "tmp" in locals():
            tmp.unlink(missing_ok=True)
    return result


def _empirical(x, name, criteria, reason) -> Fit:
    m, s, sk, ku = _moments("empirical", None, x)
    return Fit("empirical", tuple(np.sort(x).tolist()), len(x), m, s, sk, ku, criteria, None,
               reason + "; no tail beyond the data (smallest and largest measured)", name)


#: the largest measurement a fit takes: the fourth moment of 1e75 is 1e300, near a double's limit
HUGE = 1e75


def _checked(values, name) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or len(x) < MIN_ROWS:
        raise ProblemError(f"{name}: {len(x)} measurements are too few to fit a distribution (at least {MIN_ROWS})")
    if not np.all(np.isfinite(x)):
        k = int(np.flatnonzero(~np.isfinite(x))[0])
        raise ProblemError(f"{name}: measurement {k + 1} is {x[k]!r}, not a finite number")
    if np.ptp(x) == 0:
        raise ProblemError(f"{name}: every measurement is {x[0]:g}: a constant has no distribution to fit")
    if np.abs(x).max() > HUGE:          # their squares and moments would overflow every fit
        k = int(np.argmax(np.abs(x)))
        raise ProblemError(f"{name}: measurement {k + 1} is {x[k]:g}, beyond the {HUGE:g} a fit can take (its "
                           "moments overflow): give the column in another unit")
    return x


def read_columns(path) -> tuple[list[str], dict[str, list[str]]]:
    """The header and the cells of a CSV file (text, column by column).

    Raises
    ------
    ProblemError
        The file cannot be read, has no header, or a row has another number of cells.
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = [r for r in csv.reader(f) if any(cell.strip() for cell in r)]
    except OSError as err:
        raise ProblemError(f"cannot read the measurements {path}: {err.strerror}") from None
    except (UnicodeDecodeError, csv.Error) as err:
        raise ProblemError(f"{path} is not a CSV text file: {err}") from None
    if not rows:
        raise ProblemError(f"{path} is empty: a CSV file with a header row is expected")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header) or not all(header):
        raise ProblemError(f"{path}: the header must name every column once, got {', '.join(header)}")
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise ProblemError(f"{path}, row {k}: {len(r)} cells where the header has {len(header)}")
    return header, {h: [r[j].strip() for r in rows[1:]] for j, h in enumerate(header)}


def numeric_column(cells: list[str], name: str) -> np.ndarray:
    """A column's cells as numbers; a cell that is not a finite number is a ProblemError naming it."""
    try:                        # numpy parses as float() does; only a column that fails is read cell by cell
        out = np.array(cells, dtype=float)
        if np.all(np.isfinite(out)):
            return out
    except ValueError:
        pass
    out = np.empty(len(cells))
    for k, cell in enumerate(cells):
        try:
            out[k] = float(cell)
        except ValueError:
            raise ProblemError(f"{name}: row {k + 2} holds {cell!r}, not a number") from None
        if not math.isfinite(out[k]):
            raise ProblemError(f"{name}: row {k + 2} holds {cell!r}, not a finite number")
    return out


def copula_correlation(columns: dict[str, np.ndarray]) -> dict[tuple[str, str], float]:
    """The Gaussian copula's correlation of each pair of columns, 2 sin(pi rho_S / 6) from their
    Spearman rank correlation rho_S (the normal copula's relation between the two)."""
    names = list(columns)
    ranks = {n: _ranks(columns[n]) for n in names}
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            rho = float(np.corrcoef(ranks[a], ranks[b])[0, 1])
            out[(a, b)] = 2.0 * math.sin(math.pi * rho / 6.0)
    return out


def _ranks(x) -> np.ndarray:
    """Average ranks (ties share theirs)."""
    x = np.asarray(x)
    order = np.argsort(x, kind="mergesort")
    values = x[order]
    starts = np.flatnonzero(np.r_[True, values[1:] != values[:-1]])    # each run of equal values
    ends = np.r_[starts[1:], len(x)]
    ranks = np.empty(len(x))
    ranks[order] = np.repeat((starts + 1 + ends) / 2.0, ends - starts)
    return ranks


def _outside(f: Fit, lsl, usl) -> float:
    """The fitted distribution's share outside [lsl, usl]."""
    if f.family == "empirical":
        x = np.asarray(f.params)
        return float(np.mean((x < lsl) | (x > usl)))
    dist, _ = _scipy(f.family)
    return float(dist.cdf(lsl, *f.params) + dist.sf(usl, *f.params))


def capability(f: Fit, lsl: float, usl: float) -> dict:
    """Cp = (usl - lsl) / 6 sigma, Cpk = min(usl - mean, mean - lsl) / 3 sigma and the share outside."""
    return {"cp": (usl - lsl) / (6 * f.std), "cpk": min(usl - f.mean, f.mean - lsl) / (3 * f.std),
            "outside": _outside(f, lsl, usl)}


def bootstrap(f: Fit, lsl: float, usl: float, *, confidence: float = 0.95, resamples: int = 200,
              seed: int = 0) -> dict:
    """Intervals of Cp, Cpk and the share outside from a parametric bootstrap of the fit: ``resamples``
    sets of n values drawn from the fitted distribution, each refitted (the same family), their
    percentile interval at ``confidence``. The empirical distribution is resampled (a plain bootstrap)."""
    rng = np.random.default_rng(seed)
    values = {"cp": [], "cpk": [], "outside": []}
    for _ in range(resamples):
        if f.family == "empirical":
            x = rng.choice(np.asarray(f.params), size=f.n, replace=True)
        else:
            x = f.quantile(rng.standard_normal(f.n))
        try:
            g = fit(x, f.source, family=f.family, test=False) if f.family != "empirical" else \
                _empirical(_checked(x, f.source), f.source, {}, "")
        except ProblemError:
            continue
        for k, v in capability(g, lsl, usl).items():
            values[k].append(v)
    lo, hi = (1 - confidence) / 2, (1 + confidence) / 2
    return {k: (float(np.quantile(v, lo)), float(np.quantile(v, hi))) for k, v in values.items() if v}


def fitted_parameter(name: str, nominal, fit_: Fit, *, tol=None, unit=None, others: bool = False) -> Parameter:
    """The Parameter a fit makes: its mean (a shift from ``nominal``), sigma and family; ``tol`` (for the
    worst case, vertices and allocation) the given one or 3 sigma of the fit. ``others``: a spread was
    given besides the fit, which is refused."""
    with located("parameters", name):
        if others:
            raise ProblemError("a parameter fitted to measurements takes its distribution from them: "
                               "give nominal (and tol) only")
        nominal = checked_number(nominal, "nominal")
        unit_scale(unit)
        tol = 3.0 * fit_.std if tol is None else checked_number(tol, "tol", positive=True)
    return Parameter(name, nominal, tol, fit_.std, fit_.family, unit, fit_.mean - nominal, None, fit_)
