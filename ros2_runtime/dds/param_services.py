"""The six standard parameter services of a node and its /parameter_events, with rclpy's
semantics (rclpy/parameter_service.py, rclpy/node.py, Jazzy), on the Cyclone DDS backend.

Services (relative to the node, i.e. ``~/…``), all with ``qos_profile_parameters``:
``list_parameters``, ``get_parameters``, ``set_parameters``, ``set_parameters_atomically``,
``describe_parameters``, ``get_parameter_types``. As in rclpy: one undeclared name in a
get/describe/get-types request makes the whole answer empty; ``set_parameters`` sets each
parameter on its own (one result each), ``set_parameters_atomically`` all or none; a rejected
set returns ``successful: false`` with the reason and changes nothing. Every declaration and
every applied set is announced on ``/parameter_events`` (``qos_profile_parameter_events``).
"""

from typing import TYPE_CHECKING, Any

from ..msgs import Time as TimeMsg
from ..msgs import rcl_interfaces as rcl
from ..params import Parameter, ParameterType
from ..qos import qos_profile_parameter_events, qos_profile_parameters

if TYPE_CHECKING:
    from .node import DdsNode

__all__ = ["ParameterServices", "list_parameters", "to_value_msg", "from_value_msg"]

SEPARATOR = "."  # rclpy's PARAMETER_SEPARATOR_STRING

_VALUE_FIELD = {
    ParameterType.BOOL: "bool_value",
    ParameterType.INTEGER: "integer_value",
    ParameterType.DOUBLE: "double_value",
    ParameterType.STRING: "string_value",
    ParameterType.BYTE_ARRAY: "byte_array_value",
    ParameterType.BOOL_ARRAY: "bool_array_value",
    ParameterType.INTEGER_ARRAY: "integer_array_value",
    ParameterType.DOUBLE_ARRAY: "double_array_value",
    ParameterType.STRING_ARRAY: "string_array_value",
}


def to_value_msg(type_: ParameterType, value: Any) -> rcl.ParameterValue:
    """A stored value as rcl_interfaces/ParameterValue (NOT_SET when ``value`` is None)."""
    msg = rcl.ParameterValue()
    if value is None or type_ is ParameterType.NOT_SET:
        return msg
    msg.type = type_.value
    if type_ is ParameterType.BYTE_ARRAY:
        value = list(bytes(value))
    setattr(msg, _VALUE_FIELD[type_], list(value) if isinstance(value, list) else value)
    return msg


def from_value_msg(msg: Any) -> Any:
    """The Python value of a ParameterValue (None for NOT_SET); ValueError for an unknown
    type byte."""
    try:
        type_ = ParameterType(msg.type)
    except ValueError:
        raise ValueError(f"unknown parameter type {msg.type}") from None
    if type_ is ParameterType.NOT_SET:
        return None
    value = getattr(msg, _VALUE_FIELD[type_])
    if type_ is ParameterType.BYTE_ARRAY:
        return bytes(value)
    return list(value) if isinstance(value, (list, tuple)) else value


def list_parameters(names: list[str], prefixes: list[str], depth: int) -> tuple[list, list]:
    """rclpy's Node.list_parameters: (names, prefixes) for ``prefixes`` and ``depth``
    (0 = DEPTH_RECURSIVE), ``names`` in declaration order."""

    def shallow(s: str) -> bool:
        return s.count(SEPARATOR) < depth

    recursive = not prefixes and depth == 0
    out_names: list[str] = []
    out_prefixes: list[str] = []
    for name in names:
        if not recursive:
            get_all = not prefixes and shallow(name)
            if not get_all:
                matches = any(
                    name == prefix
                    or (
                        name.startswith(prefix + SEPARATOR)
                        and (depth == 0 or shallow(name[len(prefix) + 1 :]))
                    )
                    for prefix in prefixes
                )
                if not matches:
                    continue
        out_names.append(name)
        last = name.rfind(SEPARATOR)
        if last != -1 and name[:last] not in out_prefixes:
            out_prefixes.append(name[:last])
    return out_names, out_prefixes


class ParameterServices:
    """Creates the services and the event publisher on ``node`` and serves its store."""

    def __init__(self, node: "DdsNode") -> None:
        self._node = node
        self._store = node.parameter_store
        self.events = node.create_publisher(
            rcl.ParameterEvent, "/parameter_events", qos_profile_parameter_events
        )
        name = node.get_name()
        self.services = [
            node.create_service(srv, f"{name}/{suffix}", fn, qos_profile_parameters)
            for srv, suffix, fn in (
                (rcl.DescribeParameters, "describe_parameters", self._describe),
                (rcl.GetParameters, "get_parameters", self._get),
                (rcl.GetParameterTypes, "get_parameter_types", self._get_types),
                (rcl.ListParameters, "list_parameters", self._list),
                (rcl.SetParameters, "set_parameters", self._set),
                (rcl.SetParametersAtomically, "set_parameters_atomically", self._set_atomically),
            )
        ]
        self._store.add_change_listener(self._announce)

    # -- /parameter_events --------------------------------------------------------------
    def _announce(self, new: list[Parameter], changed: list[Parameter]) -> None:
        """Publish a ParameterEvent (rclpy's wording of the node: ``/ns/name``)."""
        stamp_ns = self._node.get_clock().now_ns()
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        self.events.publish(
            rcl.ParameterEvent(
                stamp=TimeMsg(sec=sec, nanosec=nsec),
                node=self._node.get_fully_qualified_name(),
                new_parameters=[self._param_msg(p) for p in new],
                changed_parameters=[self._param_msg(p) for p in changed],
            )
        )

    @staticmethod
    def _param_msg(p: Parameter) -> rcl.Parameter:
        return rcl.Parameter(name=p.name, value=to_value_msg(p.type_, p.value))

    # -- the six services ---------------------------------------------------------------
    def _list(self, request: Any, response: Any) -> Any:
        names, prefixes = list_parameters(
            self._store.declared_names(), list(request.prefixes), int(request.depth)
        )
        response.result = rcl.ListParametersResult(names=names, prefixes=prefixes)
        return response

    def _get(self, request: Any, response: Any) -> Any:
        values = []
        for name in request.names:
            if not self._store.has(name):
                return response  # rclpy: an undeclared name empties the whole answer
            p = self._store.get(name)
            if p.value is None:
                return response  # ParameterUninitializedException in rclpy: same
            values.append(to_value_msg(p.type_, p.value))
        response.values = values
        return response

    def _get_types(self, request: Any, response: Any) -> Any:
        types = []
        for name in request.names:
            if not self._store.has(name):
                return response
            types.append(self._store.get(name).type_.value)
        response.types = types
        return response

    def _describe(self, request: Any, response: Any) -> Any:
        descriptors = []
        for name in request.names:
            if not self._store.has(name):
                return response
            d = self._store.describe(name)
            descriptors.append(
                rcl.ParameterDescriptor(
                    name=d.name,
                    type=d.type_.value,
                    description=d.description,
                    additional_constraints=d.additional_constraints,
                    read_only=d.read_only,
                    dynamic_typing=False,
                    floating_point_range=[rcl.FloatingPointRange(*d.floating_point_range)]
                    if d.floating_point_range
                    else [],
                    integer_range=[rcl.IntegerRange(*d.integer_range)] if d.integer_range else [],
                )
            )
        response.descriptors = descriptors
        return response

    def _items(self, parameters: list[Any]) -> list[tuple[str, Any]] | rcl.SetParametersResult:
        items = []
        for p in parameters:
            try:
                items.append((p.name, from_value_msg(p.value)))
            except ValueError as exc:
                return rcl.SetParametersResult(successful=False, reason=str(exc))
        return items

    def _apply(self, parameters: list[Any]) -> rcl.SetParametersResult:
        items = self._items(parameters)
        if isinstance(items, rcl.SetParametersResult):
            return items
        result = self._store.set_atomically(items)
        return rcl.SetParametersResult(successful=result.successful, reason=result.reason)

    def _set(self, request: Any, response: Any) -> Any:
        response.results = [self._apply([p]) for p in request.parameters]
        return response

    def _set_atomically(self, request: Any, response: Any) -> Any:
        response.result = self._apply(list(request.parameters))
        return response
