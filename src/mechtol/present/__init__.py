"""Showing the results: the JSON records (the ``--json`` contract), text, figures, the HTML page, atomic files.

It reads the analyses' results and computes nothing an analysis module already does.
"""
