"""disturbance_injector: task-space disturbances ω(t) of the paper's robustness experiments."""

from disturbance_injector.disturbances import (
    DISTURBANCES,
    ConstantDisturbance,
    Disturbance,
    DisturbanceError,
    ExponentialDisturbance,
    LinearDisturbance,
    NoDisturbance,
    RandomDisturbance,
    SineDisturbance,
    make_disturbance,
)

__all__ = [
    "DISTURBANCES",
    "ConstantDisturbance",
    "Disturbance",
    "DisturbanceError",
    "ExponentialDisturbance",
    "LinearDisturbance",
    "NoDisturbance",
    "RandomDisturbance",
    "SineDisturbance",
    "make_disturbance",
]
