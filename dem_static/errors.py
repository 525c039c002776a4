"""Exceptions raised by dem_static."""


class UnconstrainedModelError(ValueError):
    """The boundary conditions leave a rigid-body mode free (the message names it)."""


class SolverError(RuntimeError):
    """A linear solve failed: singular factorisation, non-convergence or a non-finite result."""
