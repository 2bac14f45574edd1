"""ROS 2 service types for the Cyclone DDS backend, as rmw_cyclonedds puts them on the wire.

A service ``pkg/srv/Name`` is two messages, ``Name.Request`` and ``Name.Response``, with DDS
type names ``pkg::srv::dds_::Name_Request_`` / ``pkg::srv::dds_::Name_Response_``. On the wire
rmw_cyclonedds puts a request header ``cdds_request_header_t {uint64 guid; int64 seq;}`` in
front of the message's own fields, in requests and replies alike (rmw_cyclonedds_cpp
src/serdata.hpp, src/Serialization.cpp). Since the header is 16 bytes, the fields keep their
CDR alignment: the wire bytes are ``00 01 00 00`` + guid (LE) + seq (LE) + the message body.

:func:`srv_type` defines both messages once and derives the two wire structs
(``RequestWire`` / ``ResponseWire``: member ``cdds_request_header`` first, then the fields).
"""

import types
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import int64, uint8, uint64

from ._base import IdlStruct

__all__ = ["RequestHeader", "ServiceType", "srv_type"]

#: (field name, annotation, default factory) of one message field.
FieldSpec = tuple[str, Any, Any]


@dataclass
@annotate.final
class RequestHeader(IdlStruct, typename="cdds_request_header_t"):
    """rmw_cyclonedds's request header: ``guid`` = the instance handle of the client's request
    writer (how a client recognises its replies), ``seq`` = the request's sequence number."""

    guid: uint64 = 0
    seq: int64 = 0


def _struct(
    cls_name: str,
    typename: str,
    spec: Sequence[FieldSpec],
    constants: dict[str, Any],
    qualname: str,
) -> type:
    items = list(spec) or [("structure_needs_at_least_one_member", uint8, lambda: 0)]

    def body(ns: dict[str, Any]) -> None:
        ns["__annotations__"] = {n: a for n, a, _ in items}
        ns.update({n: field(default_factory=f) for n, _, f in items})
        ns.update(constants)

    cls = types.new_class(cls_name, (IdlStruct,), {"typename": typename}, body)
    cls.__qualname__ = qualname  # repr like rclpy's: pkg.srv.Name_Request(...)
    return annotate.final(dataclass(cls))


class ServiceType:
    """One ROS 2 service type: ``Request`` and ``Response`` message classes (what callbacks
    see), ``RequestWire`` / ``ResponseWire`` (header + fields, what goes on the wire) and the
    ROS name ``pkg/srv/Name`` (``ros_type``)."""

    def __init__(self, ros_type: str, request: type, response: type,
                 request_wire: type, response_wire: type) -> None:  # fmt: skip
        self.ros_type = ros_type
        self.Request = request
        self.Response = response
        self.RequestWire = request_wire
        self.ResponseWire = response_wire
        self._req_names = tuple(f.name for f in fields(request))
        self._rep_names = tuple(f.name for f in fields(response))

    def __repr__(self) -> str:
        return f"ServiceType({self.ros_type!r})"

    def request_to_wire(self, msg: Any, guid: int, seq: int) -> Any:
        fill = {n: getattr(msg, n) for n in self._req_names}
        return self.RequestWire(cdds_request_header=RequestHeader(guid=guid, seq=seq), **fill)

    def response_to_wire(self, msg: Any, header: RequestHeader) -> Any:
        fill = {n: getattr(msg, n) for n in self._rep_names}
        return self.ResponseWire(cdds_request_header=header, **fill)

    def request_from_wire(self, wire: Any) -> Any:
        return self.Request(**{n: getattr(wire, n) for n in self._req_names})

    def response_from_wire(self, wire: Any) -> Any:
        return self.Response(**{n: getattr(wire, n) for n in self._rep_names})


def srv_type(
    pkg: str,
    name: str,
    request_fields: Sequence[FieldSpec],
    response_fields: Sequence[FieldSpec],
    *,
    request_constants: dict[str, Any] | None = None,
    response_constants: dict[str, Any] | None = None,
) -> ServiceType:
    """Define ``pkg/srv/name`` from its two field lists (in .srv order; an empty list gets
    rosidl's ``uint8 structure_needs_at_least_one_member``) and constants."""
    header = ("cdds_request_header", RequestHeader, RequestHeader)
    classes = []
    for part, spec, consts in (
        ("Request", request_fields, request_constants or {}),
        ("Response", response_fields, response_constants or {}),
    ):
        typename = f"{pkg}::srv::dds_::{name}_{part}_"
        msg = _struct(f"{name}_{part}", typename, spec, consts, f"{pkg}.srv.{name}_{part}")
        wire_spec = [header, *[(f.name, f.type, f.default_factory) for f in fields(msg)]]
        wire = _struct(f"{name}_{part}Wire", typename, wire_spec, {}, f"{name}_{part}Wire")
        classes += [msg, wire]
    return ServiceType(f"{pkg}/srv/{name}", classes[0], classes[2], classes[1], classes[3])
