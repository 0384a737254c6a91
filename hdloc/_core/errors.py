"""The error types, for the library's own modules: defined in the public :mod:`hdloc.errors`, a
leaf module that imports nothing of hdloc."""

from ..errors import (
    HdlocError,
    IncompatibleFramesError,
    InputError,
    InputTypeError,
    MissingDependencyError,
    ModelFormatError,
    NotFittedError,
)

__all__ = [
    "HdlocError",
    "NotFittedError",
    "MissingDependencyError",
    "ModelFormatError",
    "IncompatibleFramesError",
    "InputError",
    "InputTypeError",
]
