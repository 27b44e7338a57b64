"""The exact event-driven solver for piecewise-linear piles and inflows."""

from .solver import ExactRun, run_exact, solve_exact

__all__ = ["ExactRun", "run_exact", "solve_exact"]
