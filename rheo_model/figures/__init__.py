"""Figures drawn from the solvers (matplotlib): the solver core never imports this package."""
