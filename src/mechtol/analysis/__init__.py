"""The analyses: each takes the position it analyses (a `Solution`, a `Sweep`) and returns a frozen result.

DLM, the ellipse and ellipsoid, worst case, Monte Carlo and its precision, capability, second-order moments,
reliability, bands, Sobol indices, model form, the comparison of methods, allocation and design.
They never read files or print: :mod:`mechtol.present`, :mod:`mechtol.cli` and :mod:`mechtol.reproduce` do.
"""
