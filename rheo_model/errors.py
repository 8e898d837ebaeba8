"""Errors raised by the continuum library.

All derive from built-in exceptions so that callers (and the `rheo` CLI) can catch
them as ``ValueError`` (bad input) or ``RuntimeError`` (numerical failure).
"""


class ModelValidityError(ValueError):
    """The requested state lies outside the range where the model holds.

    Example: the self-activated model (eq. 3.4) needs |τ|/P < μ2 everywhere, since
    the stress barrier μ2·P − |τ| vanishes there.
    """


class GeometryNotDefined(ModelValidityError):
    """A law has no form for this geometry (its solve cannot be posed); ``reason`` says why
    (a sentence).

    Parameters
    ----------
    law, geometry : str
        The law's name (rheo_model.law.LAWS) and the geometry's, for the message.
    reason : str
        Why the law has no form there.
    """

    def __init__(self, law, geometry, reason):
        super().__init__(f"the {law} model is not defined for the {geometry} geometry: {reason}")
        self.reason = reason


class ConvergenceError(RuntimeError):
    """An iterative solve stopped before its residual met the tolerance.

    Parameters
    ----------
    message : str
        What failed; the residual is appended to it.
    residual : float
        The solve's relative residual (dimensionless) when it stopped.

    Attributes
    ----------
    residual : float
        As given.
    """

    def __init__(self, message, residual):
        super().__init__(f"{message} (residual {residual:.3e})")
        self.residual = residual
