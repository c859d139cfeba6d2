#!/usr/bin/env python3
"""rclpy side of the sim_node tests: drives the simulated arm the way any ROS 2 client
would (arm_planner_msgs/JointVelocity on /joint_velocity_cmd) and reports what
/joint_states, /scene and /robot_description showed, as one JSON object on stdout.
"""
import argparse
import json
import math
import sys
import time

import rclpy
import rclpy.executors
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy

ARM = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]


def out(obj):
    print(json.dumps(obj), flush=True)


class Client:
    def __init__(self, node):
        from sensor_msgs.msg import JointState
        from arm_planner_msgs.msg import JointVelocity, GripperCommand
        self.node = node
        self.states = []  # (monotonic, name->(pos, vel))
        node.create_subscription(JointState, "/joint_states", self._on_state, 10)
        self.cmd = node.create_publisher(JointVelocity, "/joint_velocity_cmd", 10)
        self.grip = node.create_publisher(GripperCommand, "/gripper_cmd", 10)
        self.JointVelocity = JointVelocity

    def _on_state(self, msg):
        d = {n: (p, v) for n, p, v in zip(msg.name, msg.position, msg.velocity)}
        self.states.append((time.monotonic(), d, list(msg.name)))

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.005)

    def wait_ready(self, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
            if self.states and self.cmd.get_subscription_count() > 0:
                return True
        return False

    def latest(self):
        return self.states[-1][1]

    def send(self, names, velocity):
        m = self.JointVelocity()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.name = names
        m.velocity = velocity
        self.cmd.publish(m)

    def drive(self, velocity, seconds, rate=60.0, names=ARM):
        end = time.monotonic() + seconds
        nxt = time.monotonic()
        while time.monotonic() < end:
            self.send(names, velocity)
            nxt += 1.0 / rate
            while time.monotonic() < nxt:
                rclpy.spin_once(self.node, timeout_sec=max(0.0, nxt - time.monotonic()))

    def max_speed_since(self, t0):
        return max((abs(v) for t, d, _ in self.states if t >= t0 for n, (p, v) in d.items() if n in ARM),
                   default=0.0)


def cmd_drive(node, a):
    c = Client(node)
    if not c.wait_ready(a.timeout):
        out({"error": "no /joint_states or no subscriber on /joint_velocity_cmd"})
        return 2
    c.spin_for(0.3)
    before = c.latest()
    names = list(c.states[-1][2])
    vel = [0.0] * 6
    vel[ARM.index(a.joint)] = a.velocity
    t_start = time.monotonic()
    c.drive(vel, a.seconds)
    t_stop = time.monotonic()
    moving = c.latest()
    c.spin_for(0.6)
    after = c.latest()
    # When did the commanded joint come to rest after the commands stopped?
    rest_at = None
    for t, d, _ in c.states:
        if t >= t_stop and abs(d[a.joint][1]) < 1e-3:
            rest_at = t - t_stop
            break
    out({
        "names": names,
        "before": {n: before[n][0] for n in ARM},
        "moving_velocity": {n: moving[n][1] for n in ARM},
        "after": {n: after[n][0] for n in ARM},
        "after_velocity": {n: after[n][1] for n in ARM},
        "drive_seconds": t_stop - t_start,
        "rest_after_stop_s": rest_at,
        "state_rate_hz": sum(1 for t, _, _ in c.states if t_start <= t <= t_stop) / (t_stop - t_start),
    })
    return 0


def cmd_bad_commands(node, a):
    c = Client(node)
    if not c.wait_ready(a.timeout):
        out({"error": "not ready"})
        return 2
    c.spin_for(0.3)
    before = c.latest()
    t0 = time.monotonic()
    bad = [
        (ARM, [math.nan] + [0.5] * 5),
        (ARM, [0.5] * 5 + [math.inf]),
        (ARM[:5], [0.5] * 5),
        (ARM, [0.5] * 5),
        (["elbow"] + ARM[1:], [0.5] * 6),
        (["joint1"] * 6, [0.5] * 6),
        ([], [0.5] * 4),
    ]
    for names, vel in bad:
        c.drive(vel, 0.25, names=names)
    c.spin_for(0.3)
    after = c.latest()
    out({
        "max_speed": c.max_speed_since(t0),
        "max_displacement": max(abs(after[n][0] - before[n][0]) for n in ARM),
    })
    return 0


def cmd_latched(node, a):
    from std_msgs.msg import String
    from arm_planner_msgs.msg import Scene
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import qos_profile_sensor_data
    got = {}
    clock = []
    node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9),
                             qos_profile_sensor_data)
    node.create_subscription(String, "/robot_description", lambda m: got.setdefault("urdf", m.data), latched)
    node.create_subscription(Scene, "/scene", lambda m: got.setdefault("scene", m), latched)
    end = time.monotonic() + a.timeout
    while time.monotonic() < end and (len(got) < 2 or len(clock) < 20):
        rclpy.spin_once(node, timeout_sec=0.05)
    if len(got) < 2:
        out({"error": f"got only {sorted(got)}"})
        return 2
    scene = got["scene"]
    out({
        "urdf_len": len(got["urdf"]),
        "urdf_has_joints": all(f'name="{j}"' in got["urdf"] for j in ARM),
        "objects": [{"id": o.id, "kind": o.kind, "color": o.color,
                     "position": [o.pose.position.x, o.pose.position.y, o.pose.position.z],
                     "size": [o.size.x, o.size.y, o.size.z]} for o in scene.objects],
        "frame_id": scene.header.frame_id,
        "clock": clock,
    })
    return 0


def cmd_set_scene(node, a):
    """Sets sim_node's scene_file as `ros2 param set` does (optionally while driving
    joint1), then reports the answer, the scene, /clock and the arm's joints after it."""
    from arm_planner_msgs.msg import Scene
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import qos_profile_sensor_data
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    c = Client(node)
    scenes, clock = [], []
    node.create_subscription(Scene, "/scene", scenes.append, latched)
    node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9),
                             qos_profile_sensor_data)
    srv = node.create_client(SetParameters, "/sim_node/set_parameters")
    if not c.wait_ready(a.timeout) or not srv.wait_for_service(timeout_sec=a.timeout):
        out({"error": "sim_node not ready"})
        return 2
    c.spin_for(0.5)
    clock_before = clock[-1]
    req = SetParameters.Request(parameters=[Parameter(
        name="scene_file",
        value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=a.file))])
    if a.while_moving:
        c.drive([0.3, 0, 0, 0, 0, 0], 0.5)
    future = srv.call_async(req)
    end = time.monotonic() + a.timeout
    while not future.done() and time.monotonic() < end:
        if a.while_moving:
            c.drive([0.3, 0, 0, 0, 0, 0], 0.02)
        else:
            rclpy.spin_once(node, timeout_sec=0.05)
    if not future.done():
        out({"error": "no answer from /sim_node/set_parameters"})
        return 2
    result = future.result().results[0]
    c.spin_for(1.0)
    scene = scenes[-1]
    out({
        "successful": result.successful,
        "reason": result.reason,
        "objects": {o.id: [o.pose.position.x, o.pose.position.y, o.pose.position.z] for o in scene.objects},
        "clock_before": clock_before,
        "clock_after": clock[-1],
        "clock_monotonic": all(b > a_ for a_, b in zip(clock, clock[1:])),
        "joints": [c.latest()[n][0] for n in ARM],
    })
    return 0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--timeout", type=float, default=20.0)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("drive")
    s.add_argument("--joint", default="joint1")
    s.add_argument("--velocity", type=float, default=0.5)
    s.add_argument("--seconds", type=float, default=1.0)
    sub.add_parser("bad-commands")
    sub.add_parser("latched")
    s = sub.add_parser("set-scene")
    s.add_argument("--file", required=True)
    s.add_argument("--while-moving", action="store_true")
    a = p.parse_args()
    rclpy.init()
    node = Node("sim_client_" + a.cmd.replace("-", "_"))
    try:
        return globals()["cmd_" + a.cmd.replace("-", "_")](node, a)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
