"""Recognising where a frame comes from: the thesis's location model (Costello (2011), Ch. IV §III.I–J,
eq. 4.5) and the place recogniser by remembered frames."""

from .info import ModelInfo
from .model import LocationModel, load_model, train_location_model
from .places import (
    GreyFootageWarning,
    PlaceDescriptor,
    PlaceMatch,
    PlaceRecognizer,
    PlaceStream,
    describe_place,
)
from .results import Recognition
from .state import ModelState
from .streaming import StreamingRecognizer

__all__ = [
    "LocationModel",
    "ModelInfo",
    "ModelState",
    "Recognition",
    "load_model",
    "train_location_model",
    "StreamingRecognizer",
    "PlaceRecognizer",
    "PlaceStream",
    "PlaceMatch",
    "PlaceDescriptor",
    "describe_place",
    "GreyFootageWarning",
]


#: functions of earlier releases that are now a method: using one fails naming it (for one release)
RENAMED = {"load_places": "PlaceRecognizer.load"}


def __getattr__(name: str):
    if name in RENAMED:
        raise AttributeError(f"{__name__}.{name} is now {__name__}.{RENAMED[name]}", name=name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
