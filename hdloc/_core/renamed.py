"""Old spellings of renamed methods and attributes, kept for one release: using one fails with a
message naming the new one (``PatchMemory.fit_frames`` → ``PatchMemory.fit``), instead of a bare
``AttributeError`` that leaves the user to guess."""

from __future__ import annotations

__all__ = ["Renamed", "moved_to_constructor"]


class Renamed:
    """A class attribute standing for a name that is gone: reading or setting it raises
    ``AttributeError`` naming ``new`` (``"fit"``, or a sentence for a change of meaning), and
    ``hasattr`` answers False."""

    def __init__(self, new: str, why: str = "") -> None:
        self.new, self.why = new, why

    def __set_name__(self, owner: type, name: str) -> None:
        self.owner, self.old = owner.__name__, name

    def _fail(self, cls: type | None):
        owner = self.owner if cls is None else cls.__name__  # a subclass's name when read through it
        raise AttributeError(f"{owner}.{self.old} is now {owner}.{self.new}{self.why}", name=self.old)

    def __get__(self, obj, objtype=None):
        self._fail(objtype if objtype is not None else type(obj))

    def __set__(self, obj, value) -> None:
        self._fail(type(obj))


def moved_to_constructor(cls: str, args: tuple, kwargs: dict, signature: str) -> str:
    """The message for ``fit`` given settings (``args``, ``kwargs``) that are now ``cls``'s constructor's:
    ``cls(signature)``, each ``name=`` shown as ``name=...``."""
    given = ", ".join([*map(repr, args[:2]), *kwargs])
    return (
        f"{cls}.fit takes frames and keywords; got also {given}: these are now {cls}({signature.replace('=', '=...')})"
    )
