"""Compliant mechanisms: the exact end-loaded cantilever, pseudo-rigid-body constants, the beam FE model.

Built on :mod:`mechtol.model` (a FE frame is one more `Model`); the PRBM functions of the expression
language (``prbm_gamma``, ``prbm_ktheta``) are :mod:`mechtol.model.prbm_fits`, since problem files use them.
"""
