"""The errors hdloc raises, public (after ``gymnasium/error.py``).

Bad input raises :class:`InputError` (a ``ValueError``) or :class:`InputTypeError` (a ``TypeError``
and an ``InputError``), never a bare one; every error hdloc raises on purpose is an
:class:`HdlocError`, which the command line turns into one line and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "HdlocError",
    "NotFittedError",
    "MissingDependencyError",
    "ModelFormatError",
    "IncompatibleFramesError",
    "InputError",
    "InputTypeError",
]


class HdlocError(Exception):
    """Base class of every error hdloc raises on purpose."""


class NotFittedError(HdlocError, ValueError):
    """An estimator was used before ``fit`` (or training) gave it its fitted attributes."""


class MissingDependencyError(HdlocError, ImportError):
    """An optional package is needed; the message carries the command that installs it."""

    def __init__(self, package: str, purpose: str, extra: str | None = None) -> None:
        cmd = f'pip install "hdloc[{extra}]"' if extra else f"pip install {package}"
        super().__init__(f"{purpose} needs the optional package {package!r}; install it with: {cmd}")
        self.package = package
        self.install_command = cmd


class ModelFormatError(HdlocError, ValueError):
    """A saved model file is corrupt, truncated, or of another format version."""


class IncompatibleFramesError(HdlocError, ValueError):
    """Frames do not match what a model was trained on (size, bin layout)."""


class InputError(HdlocError, ValueError):
    """An argument or an input (a frame, an array, a setting) that hdloc cannot use; the message
    names it and says what it must be."""


class InputTypeError(InputError, TypeError):
    """An argument or an input of the wrong type."""
