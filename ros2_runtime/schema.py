"""A node's parameters written once: name, type, default, unit, meaning, range, read-only.

A :class:`Schema` (an ordered list of :class:`Spec`) drives everything that needs the list of a
node's parameters: the declarations on the node (typed, with the range or the choices as
validators and the description and read-only flag as the parameter's descriptor), ``NODE
--help``, the documentation table (:meth:`Schema.markdown`), and the keys a scenario file may
give that node::

    SCHEMA = Schema([
        Spec("duration", 20.0, "s", "sim time to run, then exit 0", low=0.0, low_open=True),
        Spec("stale_command", "zero", "", "after stale_command_timeout", choices=("zero", "hold")),
    ])
    values = SCHEMA.declare(node)                # {name: value} after --ros-args overrides
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping

from .params import ParameterType, Validator, one_of

__all__ = ["Spec", "Schema"]

_TYPES = {
    "bool": ParameterType.BOOL,
    "int": ParameterType.INTEGER,
    "double": ParameterType.DOUBLE,
    "string": ParameterType.STRING,
    "double[]": ParameterType.DOUBLE_ARRAY,
    "string[]": ParameterType.STRING_ARRAY,
    "int[]": ParameterType.INTEGER_ARRAY,
    "bool[]": ParameterType.BOOL_ARRAY,
}


def _infer(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "double"
    if isinstance(default, str):
        return "string"
    raise TypeError(f"cannot infer a parameter type from {default!r}; give type=")


@dataclass(frozen=True)
class Spec:
    """One parameter. ``type`` is one of bool, int, double, string, double[], string[], int[],
    bool[] (inferred from a scalar default); ``low``/``high`` bound a number (or every element),
    open at that end with ``low_open``/``high_open``; ``choices`` lists the allowed strings."""

    name: str
    default: Any
    unit: str = ""
    description: str = ""
    type: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False

    @property
    def kind(self) -> str:
        return self.type or _infer(self.default)

    @property
    def parameter_type(self) -> ParameterType:
        return _TYPES[self.kind]

    def range_text(self) -> str:
        if self.choices:
            return " | ".join(self.choices)
        if self.low is None and self.high is None:
            return ""
        lo = "−∞" if self.low is None else f"{self.low:g}"
        hi = "∞" if self.high is None else f"{self.high:g}"
        return (
            f"{'(' if self.low_open or self.low is None else '['}{lo}, {hi}"
            f"{')' if self.high_open or self.high is None else ']'}"
        )

    def validators(self) -> tuple[Validator, ...]:
        out: list[Validator] = []
        if self.choices:
            out.append(one_of(*self.choices))
        if self.low is not None or self.high is not None:

            def check(value: Any) -> str | None:
                return self._range_check(value)

            # what the parameter store reports as the descriptor's range (see params.in_range)
            check.bounds = (  # type: ignore[attr-defined]
                -math.inf if self.low is None else self.low,
                math.inf if self.high is None else self.high,
                self.low_open,
            )
            check.constraint = f"within {self.range_text()}"  # type: ignore[attr-defined]
            out.append(check)
        return tuple(out)

    def _range_check(self, value: Any) -> str | None:
        values = value if isinstance(value, list) else [value]
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high

        def ok(x: float) -> bool:
            if not math.isfinite(x):
                return False
            above = x > lo if self.low_open else x >= lo
            below = x < hi if self.high_open else x <= hi
            return above and below

        bad = [v for v in values if not ok(float(v))]
        if not bad:
            return None
        got = bad if isinstance(value, list) else bad[0]
        if self.high is None:
            return f"must be {'>' if self.low_open else '≥'} {self.low:g}, got {got}"
        if self.low is None:
            return f"must be {'<' if self.high_open else '≤'} {self.high:g}, got {got}"
        return f"must be within {self.range_text()}, got {got}"

    def describe(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.description}{unit}"


class Schema:
    """The ordered parameters of one node (see the module doc)."""

    def __init__(self, specs: Iterable[Spec]) -> None:
        self.specs: tuple[Spec, ...] = tuple(specs)
        names = [s.name for s in self.specs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"parameters declared twice: {sorted(dup)}")
        self._by_name = {s.name: s for s in self.specs}

    @classmethod
    def from_table(
        cls,
        table: Mapping[str, tuple[Any, str]],
        *,
        read_only: bool = False,
        types: Mapping[str, str] | None = None,
    ) -> "Schema":
        """A schema from a domain package's ``{name: (default, description)}`` table."""
        types = types or {}
        return cls(
            Spec(name, default, description=doc, type=types.get(name, ""), read_only=read_only)
            for name, (default, doc) in table.items()
        )

    def __iter__(self) -> Iterator[Spec]:
        return iter(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Spec:
        return self._by_name[name]

    def __add__(self, other: "Schema") -> "Schema":
        return Schema(self.specs + other.specs)

    def names(self) -> frozenset[str]:
        return frozenset(self._by_name)

    def declare(
        self,
        node: Any,
        defaults: Mapping[str, Any] | None = None,
        only: Iterable[str] | None = None,
    ) -> dict[str, Any]:
        """Declare every parameter (or those named in ``only``) on ``node`` (``defaults``
        replace the schema's, e.g. limits read from the URDF) and return ``{name: value}``
        after the command line's overrides; already declared ones are read, not declared
        again. A value outside its range or choices, or of the wrong type, raises (one line)."""
        defaults = defaults or {}
        out: dict[str, Any] = {}
        specs = self.specs if only is None else tuple(self[n] for n in only)
        for spec in specs:
            if node.has_parameter(spec.name):
                out[spec.name] = node.get_parameter(spec.name).value
                continue
            p = node.declare_parameter(
                spec.name,
                defaults.get(spec.name, spec.default),
                type_=spec.parameter_type,
                read_only=spec.read_only,
                validators=spec.validators(),
                description=spec.describe(),
            )
            out[spec.name] = p.value
        return out

    def help(self, node_name: str, usage: str = "") -> str:
        """``NODE --help``: usage and every parameter with type, default, unit and meaning."""
        lines = [
            f"usage: {node_name} [--help] [--ros-args [-p NAME:=VALUE]... "
            f"[--params-file FILE] [-r FROM:=TO]...]",
            "",
        ]
        if usage:
            lines += [usage.rstrip(), ""]
        lines.append(
            "parameters (ROS 2: -p NAME:=VALUE, or a params file's "
            f"'{node_name}: ros__parameters:' section):"
        )
        width = max(len(s.name) for s in self.specs)
        for s in self.specs:
            extra = [f"default {s.default!r}"]
            if s.unit:
                extra.append(s.unit)
            if s.range_text():
                extra.append(s.range_text())
            if s.read_only:
                extra.append("read-only")
            lines.append(f"  {s.name:<{width}}  {s.kind:<9} {s.description} ({'; '.join(extra)})")
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """The documentation table (msgs_conventions.md holds one per node)."""
        rows = [
            "| parameter | type | default | unit | range | meaning |",
            "|---|---|---|---|---|---|",
        ]
        for s in self.specs:
            ro = " (read-only)" if s.read_only else ""
            d = "`" + repr(s.default).replace("|", "\\|") + "`"
            desc = s.description.replace("|", "\\|")
            rng = s.range_text().replace("|", "\\|")
            rows.append(f"| `{s.name}` | {s.kind} | {d} | {s.unit} | {rng} | {desc}{ro} |")
        return "\n".join(rows) + "\n"
