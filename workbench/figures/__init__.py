"""Matplotlib figures, one module per kind of result.

Every drawing function builds a :class:`matplotlib.figure.Figure` directly, without pyplot, so
that drawing needs no display and never changes the backend a user (or a notebook) chose.
"""
