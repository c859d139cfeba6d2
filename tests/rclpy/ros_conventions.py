"""What a ROS 2 user's tools see of the graph's conventions, with rclpy on the other end.
Each verb prints one JSON line.

  ros_conventions.py clock                  /clock's types as the graph lists them, and
                                            rosgraph_msgs/Clock messages received on it
  ros_conventions.py parameter_events NODE PARAM DOUBLE
                                            sets PARAM of NODE to DOUBLE (accepted), then to
                                            an integer (a type change: refused), and reports
                                            the /parameter_events seen and the QoS of the
                                            node's /parameter_events writer
  ros_conventions.py watch_nodes SECONDS    every node seen on the domain for SECONDS
"""

import json
import sys
import time

import rclpy
import rclpy.qos
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock


def spin_until(node, done, timeout):
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return done()


def clock(node):
    types = {}

    def listed():
        types.clear()
        types.update({n: t for n, t in node.get_topic_names_and_types()})
        # Every node subscribes /clock; sim_node also publishes it.
        return "/clock" in types and node.count_publishers("/clock") > 0 and node.count_subscribers("/clock") >= 2

    spin_until(node, listed, 30)
    stamps = []
    qos = rclpy.qos.QoSProfile(depth=10, reliability=rclpy.qos.ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Clock, "/clock", lambda m: stamps.append(m.clock.sec + m.clock.nanosec * 1e-9), qos)
    spin_until(node, lambda: len(stamps) >= 5, 20)
    return {
        "types": types.get("/clock", []),
        "publishers": node.count_publishers("/clock"),
        "subscribers": node.count_subscribers("/clock"),
        "received": len(stamps),
        "increasing": all(b > a for a, b in zip(stamps, stamps[1:])),
    }


def value_of(v):
    return {
        ParameterType.PARAMETER_DOUBLE: ("double", v.double_value),
        ParameterType.PARAMETER_INTEGER: ("integer", v.integer_value),
        ParameterType.PARAMETER_BOOL: ("bool", v.bool_value),
        ParameterType.PARAMETER_STRING: ("string", v.string_value),
    }.get(v.type, (str(v.type), None))


def parameter_events(node, target, name, value):
    events = []
    qos = rclpy.qos.qos_profile_parameter_events
    node.create_subscription(
        ParameterEvent,
        "/parameter_events",
        lambda e: events.append(
            {
                "node": e.node,
                "changed": [{"name": p.name, "value": value_of(p.value)} for p in e.changed_parameters],
                "new": len(e.new_parameters),
                "deleted": len(e.deleted_parameters),
            }
        ),
        qos,
    )
    client = node.create_client(SetParameters, target + "/set_parameters")
    client.wait_for_service(timeout_sec=30)
    # Let the event subscription match the node's writer before anything changes.
    spin_until(node, lambda: node.count_publishers("/parameter_events") >= 1, 10)
    spin_for = time.monotonic() + 1.0
    spin_until(node, lambda: time.monotonic() > spin_for, 2)

    def set_to(pvalue):
        req = SetParameters.Request(parameters=[Parameter(name=name, value=pvalue)])
        fut = client.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10)
        r = fut.result().results[0]
        return r.successful, r.reason

    ok, reason = set_to(ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
    wrong_ok, wrong_reason = set_to(ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value) + 1))
    spin_until(node, lambda: any(e["node"] == target for e in events), 10)
    t = time.monotonic() + 1.0
    spin_until(node, lambda: time.monotonic() > t, 2)
    writers = [
        {
            "node": "/" + i.node_name if not i.node_namespace.strip("/") else i.node_namespace + "/" + i.node_name,
            "durability": i.qos_profile.durability.name.lower(),
            "reliability": i.qos_profile.reliability.name.lower(),
        }
        for i in node.get_publishers_info_by_topic("/parameter_events")
    ]
    return {
        "set_ok": ok,
        "set_reason": reason,
        "wrong_ok": wrong_ok,
        "wrong_reason": wrong_reason,
        "events": [e for e in events if e["node"] == target],
        "writers": writers,
    }


def watch_nodes(node, seconds):
    seen = set()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        seen.update(ns.rstrip("/") + "/" + n for n, ns in node.get_node_names_and_namespaces())
    seen.discard("/ros_conventions")
    return {"nodes": sorted(seen)}


def main():
    rclpy.init()
    node = rclpy.create_node("ros_conventions")
    verb = sys.argv[1]
    if verb == "clock":
        out = clock(node)
    elif verb == "parameter_events":
        out = parameter_events(node, sys.argv[2], sys.argv[3], float(sys.argv[4]))
    elif verb == "watch_nodes":
        print(json.dumps({"watching": True}), flush=True)
        out = watch_nodes(node, float(sys.argv[2]))
    else:
        sys.exit("unknown verb %r" % verb)
    print(json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
