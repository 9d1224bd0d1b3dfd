"""Finite-element Euler-Bernoulli beam with bonded PZT patches (paper Section II)."""
