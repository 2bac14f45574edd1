"""A node with parameters of every kind, for the parameter-service tests:
``python param_node.py [--ros-args ...]``. Prints READY once its services exist, then spins
until SIGINT/SIGTERM. Every applied set is printed as ``APPLIED name=value`` (post-set hook);
a set of ``gain`` above ``gain_limit`` is vetoed by its on-set callback. It also serves
``~/enable`` (std_srvs/SetBool: sets ``enabled``, answers with the previous value)."""

import sys

import ros2_runtime as rt


def main() -> int:
    rt.init(sys.argv)
    node = rt.create_node("param_node", args=sys.argv)
    node.declare_parameter("gain", 2.5, validators=[rt.in_range(0.0, 10.0)],
                           description="proportional gain [1/s]")  # fmt: skip
    node.declare_parameter("gain_limit", 8.0, validators=[rt.positive])
    node.declare_parameter("rate_hz", 1000.0, read_only=True, validators=[rt.positive])
    node.declare_parameter("steps", 5, validators=[rt.in_range(1, 100)])
    node.declare_parameter("mode", "paper", validators=[rt.one_of("paper", "viability")])
    node.declare_parameter("enabled", True)
    node.declare_parameter("joints", ["j1", "j2"])
    node.declare_parameter("limits.upper", [1.0, 2.0])
    node.declare_parameter("limits.lower", [-1.0, -2.0])
    node.declare_parameter("ids", [1, 2, 3])
    Result = rt.get_message_type("rcl_interfaces/msg/SetParametersResult")

    def vet(params: list) -> object:
        limit = node.get_parameter("gain_limit").value
        for p in params:
            if p.name == "gain" and p.value > limit:
                return Result(successful=False, reason=f"gain {p.value} above gain_limit {limit}")
        return Result(successful=True)

    def applied(params: list) -> None:
        for p in params:
            print(f"APPLIED {p.name}={p.value!r}", flush=True)

    SetBool = rt.get_service_type("std_srvs/srv/SetBool")

    def on_enable(request: object, response: object) -> object:
        before = node.get_parameter("enabled").value
        node.set_parameter("enabled", request.data)
        response.success = True
        response.message = f"enabled was {before}"
        return response

    node.create_service(SetBool, "~/enable", on_enable)
    node.add_on_set_parameters_callback(vet)
    node.add_post_set_parameters_callback(applied)
    print("READY", flush=True)
    rt.spin(node)
    rt.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
