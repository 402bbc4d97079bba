"""Domain errors of pneumo-twin.

The physics core raises :class:`DomainError` (a ``ValueError``) for a parameter outside its
physical range; commands and nodes catch it and report one line, never a traceback.

Offers: DomainError, ConfigError, SimulationError.
"""

__all__ = ["DomainError", "ConfigError", "SimulationError"]


class DomainError(ValueError):
    """A parameter outside its allowed range.

    Parameters
    ----------
    parameter : str
        Name (or dotted key path) of the bad parameter, e.g. ``"orifice.sonic_conductance"``.
    value : object
        The rejected value.
    constraint : str
        The allowed range with its unit, e.g. ``"> 0 m^3/(s Pa)"``.
    """

    def __init__(self, parameter, value, constraint):
        self.parameter = parameter
        self.value = value
        self.constraint = constraint
        super().__init__(f"{parameter} = {value!r}: must be {constraint}")


class ConfigError(ValueError):
    """One or more problems in a configuration file.

    ``problems`` holds one line per problem, each naming the file, the key path, the bad value
    and the allowed range; ``str()`` joins them with newlines.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class SimulationError(RuntimeError):
    """A simulation that cannot go on or does not converge: integrator step-size underflow,
    a piston that never reaches its end-stop, no periodic steady state within the cycle limit.
    The message names the unit, the time and the reason."""
