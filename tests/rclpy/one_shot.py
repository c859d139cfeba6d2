"""One-shot publishes of /instruction right after another participant left, the pattern
that lost instructions: `ros2 topic echo --once /scene` then `ros2 topic pub --once
/instruction ...`, over and over. Each is its own process, as with the `ros2` command line.

  one_shot.py run N PREFIX    N rounds: a participant comes and goes, then a one-shot
                              publisher sends "PREFIX-<i>"; prints one JSON line at the end
  one_shot.py leave           a participant that subscribes /scene, spins briefly, exits
  one_shot.py publish TEXT    what `ros2 topic pub --once` does (ros2cli, jazzy): a node,
                              0.5 s of discovery, a publisher with the default profile,
                              waiting for one matched subscription, one publish, 0.1 s of
                              keep-alive, then the node destroyed and the process gone
"""

import json
import os
import subprocess
import sys
import time

import rclpy
import rclpy.qos
from std_msgs.msg import String


def node_like_ros2cli():
    rclpy.init()
    return rclpy.create_node("_ros2cli_%d" % os.getpid(), start_parameter_services=False)


def spin_for(node, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def leave():
    node = node_like_ros2cli()
    qos = rclpy.qos.QoSProfile(
        depth=1,
        reliability=rclpy.qos.ReliabilityPolicy.RELIABLE,
        durability=rclpy.qos.DurabilityPolicy.TRANSIENT_LOCAL,
    )
    node.create_subscription(String, "/scene_probe", lambda m: None, qos)
    spin_for(node, 0.6)
    node.destroy_node()
    rclpy.try_shutdown()


def publish(text):
    node = node_like_ros2cli()
    spin_for(node, 0.5)
    qos = rclpy.qos.QoSPresetProfiles.get_from_short_key("default")
    pub = node.create_publisher(String, "/instruction", qos)
    end = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.1)
    matched = pub.get_subscription_count() >= 1
    pub.publish(String(data=text))
    print("publishing #1" if matched else "no subscriber", flush=True)
    time.sleep(0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0 if matched else 1)


def run(n, prefix):
    me = os.path.abspath(__file__)
    sent, unmatched = [], []
    for i in range(n):
        subprocess.run([sys.executable, "-u", me, "leave"], timeout=60, check=False)
        text = "%s-%d" % (prefix, i)
        p = subprocess.run(
            [sys.executable, "-u", me, "publish", text],
            timeout=60,
            capture_output=True,
            text=True,
            check=False,
        )
        (sent if "publishing #1" in p.stdout else unmatched).append(text)
    print(json.dumps({"sent": sent, "unmatched": unmatched}), flush=True)


if __name__ == "__main__":
    verb = sys.argv[1]
    if verb == "run":
        run(int(sys.argv[2]), sys.argv[3])
    elif verb == "leave":
        leave()
    elif verb == "publish":
        publish(sys.argv[2])
    else:
        sys.exit("unknown verb %r" % verb)
