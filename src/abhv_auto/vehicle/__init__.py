"""The ABHV longitudinal model: parameters, sympy -> C generation, operational
constraints, trim, modal analysis and time simulation.  Importing it registers the
generated model with the engine (provider 'abhv'; its modules load on first use)
and the vehicle's named quantities ('de', 'alpha', ... in deg) for diagrams and
Result.column."""
from ..engine.models import register_provider as _register_provider
from . import quantities as _quantities  # noqa: F401 (registers the names)


def _load_model(**kwargs):
    """The generated model (vehicle.equations.load_model), imported on first use;
    importing equations replaces this entry by load_model itself."""
    from .equations import load_model
    return load_model(**kwargs)


_register_provider("abhv", _load_model)
