"""Constraint models shared by the fitter (``sctlearn.fit``) and the SCT runtime.

Importing this package registers every built-in model; look them up by name with
:func:`get_model_class` or rebuild them with :func:`from_dict`.
"""

from sctlearn.constraints.base import (
    ConstraintModel,
    from_dict,
    get_model_class,
    model_names,
    register,
)

__all__ = ["ConstraintModel", "from_dict", "get_model_class", "model_names", "register"]
