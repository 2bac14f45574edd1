"""Exceptions of ros2_runtime: one hierarchy, each carrying what failed."""

__all__ = [
    "ArgumentError",
    "BackendError",
    "NameError_",
    "ParameterAlreadyDeclaredError",
    "ParameterError",
    "ParameterNotDeclaredError",
    "ParameterTypeError",
    "ParameterValueError",
    "ParametersFileError",
    "Ros2RuntimeError",
]


class Ros2RuntimeError(Exception):
    """Base of every error raised by ros2_runtime."""


class BackendError(Ros2RuntimeError):
    """The requested backend is unknown or cannot be loaded."""


class ArgumentError(Ros2RuntimeError):
    """A malformed ``--ros-args`` command line."""


class NameError_(Ros2RuntimeError):  # NameError is a builtin
    """An invalid node name, namespace or topic name."""


class ParametersFileError(Ros2RuntimeError):
    """A ``--params-file`` that rcl would reject."""


class ParameterError(Ros2RuntimeError):
    """Base of parameter errors; ``name`` is the parameter concerned."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(message)
        self.name = name


class ParameterNotDeclaredError(ParameterError):
    pass


class ParameterAlreadyDeclaredError(ParameterError):
    pass


class ParameterTypeError(ParameterError):
    """A value of the wrong type; ``expected`` and ``got`` are ParameterType names."""

    def __init__(self, name: str, expected: str, got: str, value: object) -> None:
        message = f"parameter '{name}' expects type {expected}, got {got} ({value!r})"
        super().__init__(name, message)
        self.expected = expected
        self.got = got


class ParameterValueError(ParameterError):
    """A value of the right type that its validator rejects."""
