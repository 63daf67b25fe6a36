"""Bags written and read by the `rosbags` library, an independent implementation of rosbag2 and
CDR, for the tests of sensor-models' bag reader and writer.

    python rosbags_tool.py write SPEC.json BAG_DIR   # a bag from the spec (see write())
    python rosbags_tool.py read BAG_DIR OUT.json     # every /scan, /tf, /tf_static and pose
                                                     # message of a bag, as JSON
"""

import json
import math
import sys

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types


def quaternion(yaw, roll=0.0):
    """x, y, z, w of a yaw about z after a roll about x (R = Rz(yaw) Rx(roll))."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (cy * sr, sy * sr, sy * cr, cy * cr)


def stamp(sec, nanosec):
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def header(sec, nanosec, frame):
    return T["std_msgs/msg/Header"](stamp=stamp(sec, nanosec), frame_id=frame)


def transform(sec, nanosec, parent, child, x, y, yaw, roll=0.0):
    q = quaternion(yaw, roll)
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(sec, nanosec, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def write(spec_path, out):
    """The spec: storage ("mcap" or "sqlite3"), frames {odom, base, laser, map}, mount [x, y,
    yaw], upside_down, scans [{sec, nanosec, angle_min, angle_max, angle_increment, range_min,
    range_max, ranges}], odometry and truth [[x, y, yaw]] per scan, tf_static (write it or not),
    tf_shift_ns (added to every /tf stamp), scan_type (the scan topic's type)."""
    spec = json.load(open(spec_path))
    f = spec["frames"]
    plugin = StoragePlugin.MCAP if spec["storage"] == "mcap" else StoragePlugin.SQLITE3
    shift = spec.get("tf_shift_ns", 0)
    tf_type = "tf2_msgs/msg/TFMessage"
    scan_type = spec.get("scan_type", "sensor_msgs/msg/LaserScan")
    pose_type = "geometry_msgs/msg/PoseStamped"
    with Writer(out, version=9, storage_plugin=plugin) as w:
        static = w.add_connection("/tf_static", tf_type, typestore=STORE)
        tf = w.add_connection("/tf", tf_type, typestore=STORE)
        scan_c = w.add_connection("/scan", scan_type, typestore=STORE)
        truth_c = w.add_connection("/ground_truth", pose_type, typestore=STORE)
        first = spec["scans"][0]
        t0 = first["sec"] * 1_000_000_000 + first["nanosec"]
        if spec.get("tf_static", True):
            mx, my, myaw = spec["mount"]
            roll = math.pi if spec.get("upside_down") else 0.0
            # The mount through an intermediate frame, as robot_state_publisher writes it.
            msg = T[tf_type](
                transforms=[
                    transform(first["sec"], first["nanosec"], f["base"], "base_link", 0.0, 0.0, 0.0),
                    transform(first["sec"], first["nanosec"], "base_link", f["laser"], mx, my, myaw, roll),
                ]
            )
            w.write(static, t0, STORE.serialize_cdr(msg, tf_type))
        received = t0
        for s, odom, truth in zip(spec["scans"], spec["odometry"], spec["truth"]):
            ts = s["sec"] * 1_000_000_000 + s["nanosec"] + shift
            # The recorder's clock never goes back, whatever the stamps do.
            received = t = max(received + 1, s["sec"] * 1_000_000_000 + s["nanosec"])
            msg = T[tf_type](
                transforms=[
                    transform(ts // 1_000_000_000, ts % 1_000_000_000, f["odom"], f["base"], *odom)
                ]
            )
            w.write(tf, t, STORE.serialize_cdr(msg, tf_type))
            if scan_type == "sensor_msgs/msg/LaserScan":
                scan = T[scan_type](
                    header=header(s["sec"], s["nanosec"], f["laser"]),
                    angle_min=s["angle_min"],
                    angle_max=s["angle_max"],
                    angle_increment=s["angle_increment"],
                    time_increment=0.0,
                    scan_time=0.0,
                    range_min=s["range_min"],
                    range_max=s["range_max"],
                    ranges=np.array(s["ranges"], dtype=np.float32),
                    intensities=np.array([], dtype=np.float32),
                )
            else:
                scan = T[scan_type](data=f"scan {t}")
            w.write(scan_c, t, STORE.serialize_cdr(scan, scan_type))
            q = quaternion(truth[2])
            pose = T[pose_type](
                header=header(s["sec"], s["nanosec"], f["map"]),
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=truth[0], y=truth[1], z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            )
            w.write(truth_c, t, STORE.serialize_cdr(pose, pose_type))


def read(bag, out):
    result = {"scans": [], "tf": [], "tf_static": [], "poses": [], "topics": {}}
    with Reader(bag) as r:
        for c in r.connections:
            result["topics"][c.topic] = c.msgtype
        for c, t, raw in r.messages():
            msg = STORE.deserialize_cdr(raw, c.msgtype)
            if c.msgtype == "sensor_msgs/msg/LaserScan":
                result["scans"].append(
                    {
                        "log_time": t,
                        "sec": msg.header.stamp.sec,
                        "nanosec": msg.header.stamp.nanosec,
                        "frame": msg.header.frame_id,
                        "angle_min": float(msg.angle_min),
                        "angle_increment": float(msg.angle_increment),
                        "range_min": float(msg.range_min),
                        "range_max": float(msg.range_max),
                        # JSON has no NaN or inf: null.
                        "ranges": [float(v) if math.isfinite(v) else None for v in msg.ranges],
                    }
                )
            elif c.msgtype == "tf2_msgs/msg/TFMessage":
                for tr in msg.transforms:
                    v, q = tr.transform.translation, tr.transform.rotation
                    result["tf_static" if c.topic == "/tf_static" else "tf"].append(
                        {
                            "sec": tr.header.stamp.sec,
                            "nanosec": tr.header.stamp.nanosec,
                            "parent": tr.header.frame_id,
                            "child": tr.child_frame_id,
                            "t": [v.x, v.y, v.z],
                            "q": [q.x, q.y, q.z, q.w],
                        }
                    )
            elif c.msgtype == "geometry_msgs/msg/PoseStamped":
                p, q = msg.pose.position, msg.pose.orientation
                result["poses"].append(
                    {
                        "topic": c.topic,
                        "sec": msg.header.stamp.sec,
                        "nanosec": msg.header.stamp.nanosec,
                        "frame": msg.header.frame_id,
                        "t": [p.x, p.y, p.z],
                        "q": [q.x, q.y, q.z, q.w],
                    }
                )
    json.dump(result, open(out, "w"))


if __name__ == "__main__":
    {"write": write, "read": read}[sys.argv[1]](sys.argv[2], sys.argv[3])
