"""The ABHV longitudinal model: parameters, sympy -> C generation, operational
constraints, trim, modal analysis and time simulation.  Importing it registers the
generated model with the engine (provider 'abhv') and the vehicle's named
quantities ('de', 'alpha', ... in deg) for diagrams and Result.column."""
from . import equations as _equations  # noqa: F401 (registers the provider)
from . import quantities as _quantities  # noqa: F401 (registers the names)
