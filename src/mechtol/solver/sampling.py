"""The designs a Monte Carlo draws its standard normals from: random, Latin hypercube, scrambled Sobol.

Each block of :data:`mechtol.analysis.montecarlo.BLOCK` samples is drawn from its own spawned seed, in
one of three designs, then mapped through the same copula (:func:`mechtol.model.distributions.to_parameters`):

``random``  independent standard normals (numpy's default generator); the design of every
            result before this module.
``lhs``     a Latin hypercube: each draw's block of samples has one point in each of BLOCK equal-
            probability strata, randomly paired across draws (scipy.stats.qmc.LatinHypercube).
``qmc``     a scrambled Sobol sequence of BLOCK = 2^13 points (scipy.stats.qmc.Sobol, Owen
            scrambling): low discrepancy within a block, and each block an independent
            randomisation, so the blocks are independent replicates.

Both stratified designs converge faster than random sampling for smooth outputs (the standard
deviation's error falls nearly as 1/N for QMC, against 1/sqrt(N)); tail probabilities gain less.
Uniforms are mapped to normals by the inverse normal CDF, clipped an ulp away from 0 and 1.

scipy.stats takes half a second to import: it is imported here when a stratified design is asked
for, not with the package.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError

__all__ = ["DESIGNS", "standard_normals", "check_design", "seed_sequence"]

#: the sampling designs a Monte Carlo may use
DESIGNS = ("random", "lhs", "qmc")
_EPS = 2.0**-53


def seed_sequence(seed) -> np.random.SeedSequence:
    """``numpy.random.SeedSequence(seed)``: every seeded draw of mechtol starts here.

    >>> seed_sequence(-1)
    Traceback (most recent call last):
    ...
    mechtol.errors.ArgumentError: seed -1: a seed is an integer 0 or more (or a sequence of them)
    """
    try:
        return np.random.SeedSequence(seed)
    except (TypeError, ValueError):
        raise ArgumentError(f"seed {seed!r}: a seed is an integer 0 or more (or a sequence of them)") from None


def check_design(design: str) -> str:
    if design not in DESIGNS:
        raise ArgumentError(f"unknown sampling design {design!r} (one of: {', '.join(DESIGNS)})")
    return design


def standard_normals(design: str, seq: np.random.SeedSequence, d: int, n: int) -> np.ndarray:
    """``d`` x ``n`` standard normals of one block, drawn in ``design`` from the seed ``seq``.

    Examples
    --------
    >>> seq = np.random.SeedSequence(1)
    >>> standard_normals("random", seq, 2, 3).shape
    (2, 3)
    >>> from scipy import special
    >>> u = standard_normals("lhs", seq, 1, 1000)          # one point in every 1/1000 stratum
    >>> bool(np.all(np.diff(np.sort(special.ndtr(u[0])) * 1000 // 1) == 1))
    True
    """
    check_design(design)
    rng = np.random.default_rng(seq)
    if design == "random":
        return rng.standard_normal((d, n))
    from scipy import special
    from scipy.stats import qmc       # half a second of import, only when a stratified design is used

    engine = qmc.LatinHypercube(d, rng=rng) if design == "lhs" else qmc.Sobol(d, scramble=True, rng=rng)
    uniforms = engine.random(n).T
    return special.ndtri(np.clip(uniforms, _EPS, 1.0 - _EPS))
