"""Exceptions raised by dem_static: every expected failure is one of these, with a one-line
message naming the problem (the command line prints it and exits with status 2)."""


class DemStaticError(Exception):
    """Base of the package's own errors."""


class SceneError(DemStaticError, ValueError):
    """A scene that cannot be run; the message names the key, its value and the problem."""


class UnconstrainedModelError(DemStaticError, ValueError):
    """The boundary conditions leave a rigid-body mode free (the message names it)."""


class SolverError(DemStaticError, RuntimeError):
    """A linear solve failed: singular factorisation, non-convergence or a non-finite result."""


class ResourceError(DemStaticError, MemoryError):
    """A run that would not fit in memory or would take unreasonably long (refused up front,
    naming the quantity, the estimate and the way out), or that ran out of memory."""


class ConflictError(SceneError):
    """Two conditions act on the same edge or particles (the message names both)."""


class MechanismError(UnconstrainedModelError):
    """The boundary conditions barely hold a rigid-body mode that the loads drive (a
    near-mechanism: the answer would be mostly that rigid motion)."""


def own_errors(func):
    """Decorator: the expected failures of ``func`` that are not yet the package's own
    (ValueError, KeyError, IndexError, ArithmeticError, RecursionError, MemoryError from numpy,
    scipy or shapely deep inside a stage) re-raised as one-line package errors: a
    :class:`SceneError` (:class:`ResourceError` for memory) whose message starts with the
    original type. Package errors, KeyboardInterrupt and programming errors (TypeError,
    AttributeError) pass unchanged."""
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except DemStaticError:
            raise
        except MemoryError as error:
            raise ResourceError(f"out of memory ({error or 'MemoryError'}); use a coarser "
                                f"spacing or solver = \"amg\"") from error
        except (ValueError, KeyError, IndexError, ArithmeticError, RecursionError) as error:
            text = str(error.args[0]) if isinstance(error, KeyError) and error.args \
                else str(error)
            text = " ".join(text.split()) or type(error).__name__
            kind = "" if type(error).__name__ in ("ValueError", "GeometryError") \
                else f"{type(error).__name__}: "
            raise SceneError(f"{kind}{text}") from error
    return wrapper
