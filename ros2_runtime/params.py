"""Parameters as rcl/rclcpp give them: YAML value typing, ``--params-file`` sections,
override resolution, and a typed, validated parameter store for one node.

Typing of a plain (unquoted) YAML scalar follows rcl_yaml_param_parser: ``true/yes/on/y``
(3 casings) and their negatives are bool; what C ``strtol(s, 0)`` parses whole is an integer
(so ``0x1A`` is 26 and ``010`` is 8); what ``strtod`` parses whole is a double (``1e3``,
``.inf``, ``nan``); anything else, every quoted scalar and every ``!!str``-tagged one
(``!!str 1e3``, ``!!str y``) is a string. Block scalars (``|``, ``>``) are typed like plain
ones, as parse.c's get_value looks only at the quoted styles. A sequence takes its
elements' type, which must all be the same.
"""

import enum
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import yaml

from .arguments import ParamRule
from .errors import (
    ParameterAlreadyDeclaredError,
    ParameterNotDeclaredError,
    ParametersFileError,
    ParameterTypeError,
    ParameterValueError,
)

__all__ = [
    "OnSetCallback",
    "Parameter",
    "ParameterDescription",
    "ParameterStore",
    "ParameterType",
    "Validator",
    "in_range",
    "load_params_file",
    "not_empty",
    "one_of",
    "parse_yaml_value",
    "positive",
    "resolve_overrides",
    "SetResult",
    "own_override_names",
    "type_of",
]


class ParameterType(enum.Enum):
    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9


_ARRAY_OF = {
    ParameterType.BOOL: ParameterType.BOOL_ARRAY,
    ParameterType.INTEGER: ParameterType.INTEGER_ARRAY,
    ParameterType.DOUBLE: ParameterType.DOUBLE_ARRAY,
    ParameterType.STRING: ParameterType.STRING_ARRAY,
}
_ARRAY_TYPES = set(_ARRAY_OF.values()) | {ParameterType.BYTE_ARRAY}


class _EmptyList(list):  # type: ignore[type-arg]
    """``[]`` from YAML: a sequence whose element type the declaration decides."""


@dataclass(frozen=True)
class Parameter:
    """A parameter's name, value and type (``.value`` / ``.type_`` as in rclpy)."""

    name: str
    value: Any
    type_: ParameterType


_TRUE = {"y", "Y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"}
_FALSE = {"n", "N", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"}
_SPECIAL_FLOATS = {
    ".nan": math.nan, ".NaN": math.nan, ".NAN": math.nan,
    ".inf": math.inf, ".Inf": math.inf, ".INF": math.inf,
    "+.inf": math.inf, "+.Inf": math.inf, "+.INF": math.inf,
    "-.inf": -math.inf, "-.Inf": -math.inf, "-.INF": -math.inf,
}  # fmt: skip
_STRTOL = re.compile(r"\s*[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)\Z")
_STRTOD = re.compile(
    r"\s*[+-]?("
    r"(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?"
    r"|0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)([pP][+-]?\d+)?"
    r"|inf|infinity|nan(\([0-9A-Za-z_]*\))?"
    r")\Z",
    re.IGNORECASE,
)
_STR_TAG = "tag:yaml.org,2002:str"
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def _strtol(text: str) -> int | None:
    if not _STRTOL.match(text):
        return None
    value = int(text.strip(), 0) if not re.match(r"\s*[+-]?0[0-7]+\Z", text) else _octal(text)
    if not _INT64_MIN <= value <= _INT64_MAX:
        return None  # strtol sets ERANGE; rcl then tries strtod
    return value


def _octal(text: str) -> int:
    t = text.strip()
    sign = -1 if t.startswith("-") else 1
    return sign * int(t.lstrip("+-"), 8)


def _strtod(text: str) -> float | None:
    if text in _SPECIAL_FLOATS:
        return _SPECIAL_FLOATS[text]
    if not _STRTOD.match(text):
        return None
    t = text.strip()
    low = t.lower().lstrip("+-")
    if low.startswith("0x"):
        sign = -1.0 if t.startswith("-") else 1.0
        body = low[2:]
        if "p" not in body:
            body += "p0"
        return sign * float.fromhex("0x" + body)
    if low.startswith("nan"):
        return math.nan
    value = float(t.split("(")[0])
    if math.isinf(value) and not low.startswith("inf"):
        return None  # ERANGE overflow: rcl falls through to string
    return value


class _TagLoader(yaml.SafeLoader):
    """Composes like yaml.compose, and marks each scalar written with an explicit tag: the
    composed node alone cannot tell ``!!str 1e3`` from a plain ``1e3`` (PyYAML resolves both
    to ``str``, its YAML 1.1 float needs a dot), which rcl types differently."""

    def compose_scalar_node(self, anchor: Any) -> yaml.ScalarNode:
        tag = self.peek_event().tag
        node = super().compose_scalar_node(anchor)
        node.explicit_tag = None if tag in (None, "!") else tag  # type: ignore[attr-defined]
        return node


def _compose(text: str) -> yaml.Node | None:
    return yaml.compose(text, Loader=_TagLoader)


def _scalar(node: yaml.ScalarNode, where: str) -> tuple[Any, ParameterType]:
    text = node.value
    if getattr(node, "explicit_tag", None) == _STR_TAG:
        return text, ParameterType.STRING  # parse.c get_value: YAML_STR_TAG is a string
    if node.style in ("'", '"'):  # get_value: only the quoted styles are always strings
        return text, ParameterType.STRING
    if text == "":
        raise ParametersFileError(f"{where}: no value")
    if text in _TRUE:
        return True, ParameterType.BOOL
    if text in _FALSE:
        return False, ParameterType.BOOL
    ival = _strtol(text)
    if ival is not None:
        return ival, ParameterType.INTEGER
    dval = _strtod(text)
    if dval is not None:
        return dval, ParameterType.DOUBLE
    return text, ParameterType.STRING


def _value(node: yaml.Node, where: str) -> Any:
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node, where)[0]
    if isinstance(node, yaml.SequenceNode):
        if not node.value:
            return _EmptyList()
        items = []
        for child in node.value:
            if not isinstance(child, yaml.ScalarNode):
                raise ParametersFileError(f"{where}: nested sequences or maps are not parameters")
            items.append(_scalar(child, where))
        kinds = {kind for _, kind in items}
        if len(kinds) != 1:
            names = ", ".join(sorted(k.name for k in kinds))
            raise ParametersFileError(f"{where}: sequence should be of one type, got {names}")
        return [v for v, _ in items]
    raise ParametersFileError(f"{where}: a map is not a parameter value")


def parse_yaml_value(text: str, name: str = "?") -> Any:
    """Type a ``-p name:=text`` value as rcl does (rcl_parse_yaml_value)."""
    try:
        node = _compose(text)
    except yaml.YAMLError as exc:
        raise ParametersFileError(
            f"parameter '{name}': invalid YAML value {text!r}: {exc}"
        ) from exc
    if node is None:
        raise ParametersFileError(f"parameter '{name}': no value")
    return _value(node, f"parameter '{name}'")


def _flatten(node: yaml.Node, prefix: str, out: dict[str, Any], where: str) -> None:
    if not isinstance(node, yaml.MappingNode):
        raise ParametersFileError(f"{where}: ros__parameters must be a map")
    for key, child in node.value:
        name = f"{prefix}{key.value}"
        if isinstance(child, yaml.MappingNode):
            _flatten(child, name + ".", out, where)
        else:
            out[name] = _value(child, f"{where}: parameter '{name}'")


def _sections(
    node: yaml.Node, path: str, out: list[tuple[str, dict[str, Any]]], where: str
) -> None:
    if not isinstance(node, yaml.MappingNode):
        raise ParametersFileError(f"{where}: expected a map under {path or 'the top level'}")
    for key, child in node.value:
        if key.value == "ros__parameters":
            if not path:
                raise ParametersFileError(f"{where}: ros__parameters outside a node section")
            params: dict[str, Any] = {}
            _flatten(child, "", params, where)
            out.append((path, params))
        else:
            name = key.value.strip("/")
            segment = "/" + name if not key.value.startswith("/") or not path else key.value
            _sections(child, (path + segment) if path else "/" + name, out, where)


def load_params_file(path: str) -> list[tuple[str, dict[str, Any]]]:
    """``[(node key, {param: value})]`` in file order; node keys get a leading ``/``."""
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as exc:
        raise ParametersFileError(f"cannot read parameters file {path!r}: {exc}") from exc
    try:
        root = _compose(text)
    except yaml.YAMLError as exc:
        raise ParametersFileError(f"parameters file {path!r} is not valid YAML: {exc}") from exc
    out: list[tuple[str, dict[str, Any]]] = []
    if root is not None:
        _sections(root, "", out, f"parameters file {path!r}")
    return out


def _pattern(key: str) -> re.Pattern[str]:
    """rclcpp wildcard node keys: ``/**`` any number of tokens, ``/*`` exactly one."""
    regex = ""
    i = 0
    while i < len(key):
        if key.startswith("/**", i):
            regex += r"(/\w+)*"
            i += 3
        elif key.startswith("/*", i):
            regex += r"/\w+"
            i += 2
        else:
            regex += re.escape(key[i])
            i += 1
    return re.compile(regex + r"\Z")


def resolve_overrides(rules: list[ParamRule], node_fqn: str) -> dict[str, Any]:
    """The parameter overrides a node with ``node_fqn`` gets from ``rules``.

    rcl puts ``-p`` rules and files into one set keyed by node, in the order a key first
    appears; a later value for the same key wins. rclcpp then applies every key matching the
    node in that order, so later keys win over earlier ones.
    """
    by_key: dict[str, dict[str, Any]] = {}
    for rule in rules:
        if rule.file is not None:
            for key, params in load_params_file(rule.file):
                by_key.setdefault(key, {}).update(params)
        else:
            key = "/**" if rule.node is None else "/" + rule.node.lstrip("/")
            by_key.setdefault(key, {})[rule.name] = parse_yaml_value(rule.value, rule.name)
    result: dict[str, Any] = {}
    for key, params in by_key.items():
        if _pattern(key).match(node_fqn):
            result.update(params)
    return result


def own_override_names(rules: list[ParamRule], node_fqn: str) -> set[str]:
    """The names of the overrides addressed to this node alone: a params-file section whose
    key names the node without a wildcard, or ``-p node:name:=value``. A name there that the
    node never declares is almost certainly a typo (ROS 2 ignores it silently); wildcard
    sections (``/**``) and plain ``-p`` carry keys meant for other nodes too."""
    names: set[str] = set()
    base = node_fqn.rsplit("/", 1)[-1]
    for rule in rules:
        if rule.file is not None:
            for key, params in load_params_file(rule.file):
                last = key.rsplit("/", 1)[-1]
                if last == base and _pattern(key).match(node_fqn):  # NODE, /ns/NODE, /**/NODE
                    names.update(params)
        elif rule.node is not None and "/" + rule.node.lstrip("/") in (
            node_fqn,
            "/" + node_fqn.rsplit("/", 1)[-1],
        ):
            names.add(rule.name)
    return names


def type_of(value: Any) -> ParameterType:
    """ParameterType of a Python value; raises TypeError for values no parameter can hold."""
    if value is None:
        return ParameterType.NOT_SET
    if isinstance(value, bool):
        return ParameterType.BOOL
    if isinstance(value, int):
        return ParameterType.INTEGER
    if isinstance(value, float):
        return ParameterType.DOUBLE
    if isinstance(value, str):
        return ParameterType.STRING
    if isinstance(value, (bytes, bytearray)):
        return ParameterType.BYTE_ARRAY
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = list(value.tolist() if hasattr(value, "tolist") else value)
        if not items:
            raise TypeError("an empty sequence has no parameter type; declare it with type_=")
        kinds = {type_of(v) for v in items}
        if len(kinds) == 1 and (kind := kinds.pop()) in _ARRAY_OF:
            return _ARRAY_OF[kind]
    raise TypeError(f"{value!r} is not a parameter value")


def _normalize(value: Any) -> Any:
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    return value


Validator = Callable[[Any], "str | None"]
"""Returns None when the value is acceptable, else why not (a sentence fragment)."""


def in_range(low: float, high: float) -> Validator:
    """Every value (each element of an array) within [low, high], bounds included; the store
    reports it as the descriptor's FloatingPointRange / IntegerRange (``.bounds``)."""

    def check(value: Any) -> str | None:
        values = value if isinstance(value, list) else [value]
        bad = [v for v in values if not low <= v <= high]
        return f"must be within [{low}, {high}], got {bad}" if bad else None

    check.bounds = (low, high, False)  # type: ignore[attr-defined]
    check.constraint = f"within [{low}, {high}]"  # type: ignore[attr-defined]
    return check


def positive(value: Any) -> str | None:
    values = value if isinstance(value, list) else [value]
    bad = [v for v in values if not v > 0]
    return f"must be > 0, got {bad}" if bad else None


positive.bounds = (0, math.inf, True)  # type: ignore[attr-defined]  # (low, high, low excluded)
positive.constraint = "> 0"  # type: ignore[attr-defined]


def not_empty(value: Any) -> str | None:
    return "must not be empty" if len(value) == 0 else None


not_empty.constraint = "not empty"  # type: ignore[attr-defined]


def one_of(*choices: Any) -> Validator:
    def check(value: Any) -> str | None:
        return None if value in choices else f"must be one of {list(choices)}, got {value!r}"

    check.constraint = f"one of {list(choices)}"  # type: ignore[attr-defined]
    return check


def _float_range(bounds: tuple[float, float, bool]) -> tuple[float, float, float]:
    low, high, open_low = bounds
    low = float(low)
    if open_low:  # "> 0" as an inclusive range starts at the smallest positive double
        low = math.nextafter(low, math.inf)
    return (low, float(high), 0.0)


def _int_range(bounds: tuple[float, float, bool]) -> tuple[int, int, int] | None:
    low, high, open_low = bounds
    lo = _INT64_MIN if low == -math.inf else math.ceil(low)
    if open_low and lo == low:
        lo += 1
    hi = _INT64_MAX if high == math.inf else math.floor(high)
    lo, hi = max(lo, _INT64_MIN), min(hi, _INT64_MAX)
    return (lo, hi, 0) if lo <= hi else None


@dataclass(frozen=True)
class ParameterDescription:
    """What ``describe_parameters`` reports (rcl_interfaces/ParameterDescriptor): ranges are
    ``(from_value, to_value, step)``, inclusive, from an ``in_range``/``positive`` validator
    on a scalar INTEGER or DOUBLE; other validators are spelled out in
    ``additional_constraints``."""

    name: str
    type_: ParameterType
    description: str
    read_only: bool
    additional_constraints: str
    floating_point_range: tuple[float, float, float] | None
    integer_range: tuple[int, int, int] | None


@dataclass(frozen=True)
class SetResult:
    """Outcome of a set: ``successful`` and, if not, why (rcl_interfaces/SetParametersResult)."""

    successful: bool
    reason: str = ""


OnSetCallback = Callable[[list[Parameter]], Any]
"""Vets a set before it is applied: gets the new values, returns an object with
``.successful`` and ``.reason`` (a SetParametersResult) or a bool; a falsy result or an
exception rejects the whole set."""


@dataclass
class _Declared:
    type_: ParameterType
    value: Any
    read_only: bool
    validators: tuple[Validator, ...]
    description: str


class ParameterStore:
    """Declared parameters of one node, initialised from its overrides.

    Typed like rclpy without dynamic typing: the declared type never changes, and an override
    or set of another type is an error naming the parameter and the expected type.

    Hooks (as rclpy's ``add_on_set_parameters_callback`` / ``add_post_set_parameters_callback``):
    on-set callbacks vet every declaration and set (all of its parameters at once) after the
    type, read-only and validator checks and may reject it; post-set callbacks and change
    listeners are told afterwards, with the parameters as now stored. Listeners get
    ``(new, changed)`` lists (what /parameter_events carries).
    """

    def __init__(self, overrides: Mapping[str, Any] | None = None) -> None:
        self._overrides = dict(overrides or {})
        self._params: dict[str, _Declared] = {}
        self._on_set: list[OnSetCallback] = []
        self._post_set: list[Callable[[list[Parameter]], None]] = []
        self._listeners: list[Callable[[list[Parameter], list[Parameter]], None]] = []

    # -- hooks --------------------------------------------------------------------------
    def add_on_set_callback(self, callback: OnSetCallback) -> None:
        self._on_set.append(callback)

    def remove_on_set_callback(self, callback: OnSetCallback) -> None:
        self._on_set.remove(callback)

    def add_post_set_callback(self, callback: Callable[[list[Parameter]], None]) -> None:
        self._post_set.append(callback)

    def remove_post_set_callback(self, callback: Callable[[list[Parameter]], None]) -> None:
        self._post_set.remove(callback)

    def add_change_listener(
        self, listener: Callable[[list[Parameter], list[Parameter]], None]
    ) -> None:
        self._listeners.append(listener)

    def _vet(self, params: list[Parameter]) -> str | None:
        for callback in self._on_set:
            try:
                result = callback(list(params))
            except Exception as exc:  # a vetting callback that fails rejects
                return f"on-set callback raised {type(exc).__name__}: {exc}"
            ok = result if isinstance(result, bool) else getattr(result, "successful", None)
            if not ok:
                reason = getattr(result, "reason", "") or "rejected by an on-set callback"
                return str(reason)
        return None

    def _applied(self, new: list[Parameter], changed: list[Parameter]) -> None:
        for listener in self._listeners:
            listener(new, changed)
        for callback in self._post_set:
            callback(new + changed)

    # -- declaration --------------------------------------------------------------------
    def declare(
        self,
        name: str,
        default: Any = None,
        *,
        type_: ParameterType | None = None,
        read_only: bool = False,
        validators: tuple[Validator, ...] | list[Validator] = (),
        description: str = "",
    ) -> Parameter:
        """Declare ``name`` with a default (its type unless ``type_`` is given); an override
        from the command line or a parameters file replaces the default.

        Raises:
            ParameterAlreadyDeclaredError, ParameterTypeError, ParameterValueError.
        """
        if name in self._params:
            raise ParameterAlreadyDeclaredError(name, f"parameter '{name}' is already declared")
        default = _normalize(default)
        if type_ is None:
            try:
                type_ = type_of(default)
            except TypeError as exc:
                raise ParameterValueError(name, f"parameter '{name}': {exc}") from exc
            if type_ is ParameterType.NOT_SET:
                message = f"parameter '{name}': give a default value or type_= to declare it"
                raise ParameterValueError(name, message)
        decl = _Declared(type_, None, read_only, tuple(validators), description)
        value = self._overrides.get(name, default)
        if value is not None:
            value = self._check(name, decl, value)
        param = Parameter(name, value, type_ if value is not None else ParameterType.NOT_SET)
        reason = self._vet([param]) if self._on_set else None
        if reason is not None:
            raise ParameterValueError(name, f"parameter '{name}': {reason}")
        decl.value = value
        self._params[name] = decl
        self._applied([param], [])
        return Parameter(name, value, type_)

    def _check(self, name: str, decl: _Declared, value: Any) -> Any:
        value = _normalize(value)
        if isinstance(value, _EmptyList) or (isinstance(value, list) and not value):
            if decl.type_ in _ARRAY_TYPES:
                return []
            raise ParameterTypeError(name, decl.type_.name, "empty array", value)
        try:
            got = type_of(value)
        except TypeError:
            raise ParameterTypeError(name, decl.type_.name, type(value).__name__, value) from None
        if got is not decl.type_:
            raise ParameterTypeError(name, decl.type_.name, got.name, value)
        for validator in decl.validators:
            reason = validator(value)
            if reason is not None:
                raise ParameterValueError(name, f"parameter '{name}' {reason}")
        return value

    # -- access -------------------------------------------------------------------------
    def get(self, name: str) -> Parameter:
        decl = self._lookup(name)
        return Parameter(name, decl.value, decl.type_)

    def set(self, name: str, value: Any) -> Parameter:
        """Set one parameter (checked, vetted, then applied).

        Raises:
            ParameterNotDeclaredError, ParameterTypeError, ParameterValueError (read-only,
            a validator, or an on-set callback rejected it).
        """
        decl = self._lookup(name)
        if decl.read_only:
            raise ParameterValueError(name, f"parameter '{name}' is read-only")
        checked = self._check(name, decl, value)
        param = Parameter(name, checked, decl.type_)
        reason = self._vet([param]) if self._on_set else None
        if reason is not None:
            raise ParameterValueError(name, f"parameter '{name}': {reason}")
        was_set = decl.value is not None
        decl.value = checked
        self._applied([] if was_set else [param], [param] if was_set else [])
        return param

    def set_atomically(self, items: list[tuple[str, Any]]) -> SetResult:
        """Set all of ``items`` ``[(name, value)]`` or none (rclpy's
        ``set_parameters_atomically``): every one must be declared, writable, of its declared
        type and pass its validators, then the on-set callbacks vet them together. Never
        raises for a bad value: the reason is in the result, and nothing changed."""
        if not items:
            return SetResult(True)
        undeclared = [n for n, _ in items if n not in self._params]
        if undeclared:
            return SetResult(False, f"Invalid access to undeclared parameter(s): {undeclared}")
        staged: list[tuple[_Declared, Parameter]] = []
        for name, value in items:
            decl = self._params[name]
            if decl.read_only:
                return SetResult(False, f"Trying to set a read-only parameter: {name}.")
            if value is None:
                return SetResult(False, "Static parameter cannot be undeclared")
            try:
                checked = self._check(name, decl, value)
            except (ParameterTypeError, ParameterValueError) as exc:
                return SetResult(False, str(exc))
            staged.append((decl, Parameter(name, checked, decl.type_)))
        reason = self._vet([p for _, p in staged]) if self._on_set else None
        if reason is not None:
            return SetResult(False, reason)
        new: list[Parameter] = []
        changed: list[Parameter] = []
        for decl, param in staged:
            (changed if decl.value is not None else new).append(param)
            decl.value = param.value
        self._applied(new, changed)
        return SetResult(True)

    def describe(self, name: str) -> ParameterDescription:
        """The descriptor of a declared parameter (raises ParameterNotDeclaredError)."""
        decl = self._lookup(name)
        float_range = int_range = None
        constraints = []
        scalar = decl.type_ in (ParameterType.DOUBLE, ParameterType.INTEGER)
        for validator in decl.validators:
            bounds = getattr(validator, "bounds", None)
            if scalar and bounds is not None and float_range is None and int_range is None:
                if decl.type_ is ParameterType.DOUBLE:
                    float_range = _float_range(bounds)
                    if bounds[2]:
                        constraints.append(getattr(validator, "constraint", ""))
                    continue
                int_range = _int_range(bounds)
                if int_range is not None:
                    continue
            text = getattr(validator, "constraint", None) or getattr(validator, "__doc__", None)
            if text:
                each = "each element " if decl.type_ in _ARRAY_TYPES and bounds else ""
                constraints.append(each + text.strip().splitlines()[0])
        return ParameterDescription(
            name=name,
            type_=decl.type_,
            description=decl.description,
            read_only=decl.read_only,
            additional_constraints="; ".join(c for c in constraints if c),
            floating_point_range=float_range,
            integer_range=int_range,
        )

    def has(self, name: str) -> bool:
        return name in self._params

    def names(self) -> list[str]:
        return sorted(self._params)

    def declared_names(self) -> list[str]:
        """Names in declaration order (what rclpy's list_parameters walks)."""
        return list(self._params)

    def _lookup(self, name: str) -> _Declared:
        try:
            return self._params[name]
        except KeyError:
            raise ParameterNotDeclaredError(name, f"parameter '{name}' is not declared") from None
