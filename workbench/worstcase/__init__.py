"""Worst-case bounded disturbance search and the analytic bounds that validate it."""
