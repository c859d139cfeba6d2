#!/usr/bin/env python3
"""rclpy side of the task_planner tests: publishes an instruction exactly as
`ros2 topic pub --once /instruction std_msgs/String "{data: ...}"` would, then reports
the /subgoals and /task_status that followed, as one JSON object on stdout.
task_planner sends a plan again until an executor reports on it, and with no executor here
each plan arrives several times: a task's plan is reported once, with how many copies came
and whether any copy differed from the first.
With --rosout it also reports what task_planner logged on /rosout meanwhile (the tests
check that no secret reaches it).
"""
import argparse
import json
import sys
import time

import rclpy
import rclpy.executors
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--timeout", type=float, default=20.0)
    p.add_argument("--settle", type=float, default=1.5, help="seconds to keep listening after the last event")
    p.add_argument("--rosout", action="store_true", help="also report task_planner's /rosout messages")
    p.add_argument("instructions", nargs="+")
    a = p.parse_args()
    rclpy.init()
    node = Node("planner_client")
    from std_msgs.msg import String
    from arm_planner_msgs.msg import SubgoalArray, TaskStatus
    subgoals, statuses, copies, differing = [], [], {}, []

    def as_dict(m):
        return {
            "task_id": m.task_id, "instruction": m.instruction, "planner": m.planner,
            "frame_id": m.header.frame_id,
            "steps": [{"action_type": s.action_type, "target": s.target_description,
                       "position": [s.position.x, s.position.y, s.position.z],
                       "tolerance": s.tolerance, "speed_scale": s.speed_scale} for s in m.subgoals],
        }

    def on_subgoals(m):
        d = as_dict(m)
        first = next((x for x in subgoals if x["task_id"] == m.task_id), None)
        copies[m.task_id] = copies.get(m.task_id, 0) + 1
        if first is None:
            subgoals.append(d)
        elif first != d:
            differing.append(m.task_id)

    node.create_subscription(SubgoalArray, "/subgoals", on_subgoals, 10)
    node.create_subscription(TaskStatus, "/task_status", statuses.append,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.VOLATILE))
    rosout = []
    if a.rosout:
        from rcl_interfaces.msg import Log
        # Best effort matches a reliable publisher too; on loopback nothing is lost in practice.
        node.create_subscription(
            Log, "/rosout",
            lambda m: rosout.append(m.msg) if "task_planner" in m.name else None,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE))
    pub = node.create_publisher(String, "/instruction", 10)
    try:
        end = time.monotonic() + a.timeout
        while pub.get_subscription_count() == 0 or node.count_publishers("/subgoals") == 0:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() > end:
                print(json.dumps({"error": "task_planner not found"}), flush=True)
                return 2
        rclpy.spin_once(node, timeout_sec=0.3)
        for text in a.instructions:
            pub.publish(String(data=text))
        # Every instruction ends in a terminal state (FAILED) or in a hand-over (a SubgoalArray).
        def settled():
            failed = sum(1 for s in statuses if s.state == TaskStatus.FAILED)
            return failed + len(subgoals) >= len(a.instructions)
        while time.monotonic() < end and not settled():
            rclpy.spin_once(node, timeout_sec=0.05)
        quiet = time.monotonic() + a.settle
        while time.monotonic() < quiet:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(json.dumps({
            "subgoals": subgoals,
            "copies": copies,
            "differing_copies": differing,
            "statuses": [{"task_id": s.task_id, "state": s.state, "total": s.total_subgoals,
                          "message": s.message} for s in statuses],
            "rosout": rosout,
        }), flush=True)
        return 0
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
