"""Describing a mechanism: the declarations, the expression language, `Model`, problem files, the compiled graph.

This folder imports only the foundations beside the package's face (``errors``, ``solver_options``);
every folder above it builds on it. The order of its modules, and of the folders, is docs/architecture.md's.
"""
