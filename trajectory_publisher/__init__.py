"""trajectory_publisher: desired task-space paths r_d(t) and their derivatives."""

from trajectory_publisher.paths import (
    PATHS,
    Butterfly,
    CallablePath,
    Circle,
    Path,
    PathError,
    PathSample,
    SampledPath,
    Triangle,
    load_path_csv,
    make_path,
)

__all__ = [
    "PATHS",
    "Butterfly",
    "CallablePath",
    "Circle",
    "Path",
    "PathError",
    "PathSample",
    "SampledPath",
    "Triangle",
    "load_path_csv",
    "make_path",
]
