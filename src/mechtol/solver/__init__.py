"""The solver core: Newton, continuation, the branch test; assembly and sweeps; the batch solver; sampling designs; Dask.

It imports only :mod:`mechtol.model` and the foundations, and none of the analyses: an analysis takes
the position this folder assembles (a `Solution` or a `Sweep`).
"""
