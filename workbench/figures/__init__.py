"""Matplotlib figures, one module per kind of result; the Agg backend, no display needed."""

import matplotlib

matplotlib.use("Agg")
