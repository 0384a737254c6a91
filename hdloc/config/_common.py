"""What the config classes share: the colour-constancy names and reading a class from a dict."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ..errors import InputError

WHITE_BALANCE = (None, "grey_world", "shades_of_grey")
EXPOSURES = (None, "mean", "equalize")
MERGE_RULES = ("neighbours", "components")


def from_dict(cls: type, data: dict[str, Any]) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise InputError(f"{cls.__name__} got unknown keys {sorted(unknown)}; expected some of {sorted(names)}")
    return cls(**data)
