"""Checks of the stability proof: LMIs (cvxpy), strict positive realness, Lyapunov decrease."""
