"""Writes a simulated flight's samples as a ROS 1 bag, with the `rosbags` library (an
implementation of the bag format independent of scfuse's reader), for `tests/it/bag.rs`.

usage: write_bag.py LAYOUT COMPRESSION IN.csv OUT

OUT is a ROS 1 bag (COMPRESSION none, lz4 or bz2, of its chunks), or with COMPRESSION
`mcap` or `mcap-zstd` a ROS 2 bag (a folder, its messages in CDR in OUT/OUT.mcap, the
MCAP chunks plain or in zstd; the same layouts, but `realsense`); with `sqlite`, a ROS 2
bag stored in SQLite (OUT/OUT.db3, rosbag2's default storage up to Humble).

IN.csv: `t_s,x_mm,y_mm,yaw_rad,confidence` (a VO track in the plane, the tracker
confidence 0 to 3) or `t_s,x_mm,y_mm` (UWB fixes).
LAYOUT:
- `odometry`: realsense-ros's `/camera/odom/sample` (`nav_msgs/Odometry`, ROS axes, the
  header stamped at EPOCH + t_s, the pose covariance realsense-ros's for the confidence),
  with a `sensor_msgs/Image` topic beside it;
- `realsense`: librealsense's recorder (`/device_0/sensor_0/Pose_0/pose/transform/data`,
  `geometry_msgs/Transform` in the T265's own axes, no header: the record's time is the
  time, t_s from the recording's start), with its accel and twist topics beside it and
  the confidence among the other keys of its metadata topic (`diagnostic_msgs/KeyValue`);
- `point`: a UWB tag's `/uwb/position` (`geometry_msgs/PointStamped`, metres, stamped at
  EPOCH + t_s), with an unstamped copy `/uwb/raw` (its header at 0) beside it;
- `poses`: `/uwb/pose` (`geometry_msgs/PoseStamped`), which holds either.
COMPRESSION: none, lz4 or bz2.
"""
import csv
import math
import sys
from pathlib import Path

import numpy as np
from rosbags import rosbag1, rosbag2
from rosbags.typesys import Stores, get_typestore

EPOCH_S = 1_797_415_200
ROS2 = sys.argv[2].startswith("mcap") or sys.argv[2] == "sqlite"
ts = get_typestore(Stores.ROS2_HUMBLE if ROS2 else Stores.ROS1_NOETIC)
T = ts.types
Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
Point, Quaternion, Vector3 = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]


def stamp(t):
    ns = round(t * 1e9)
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def header(seq, t, frame="odom_frame"):
    at = stamp(t) if t is not None else Time(sec=0, nanosec=0)
    # ROS 2's header has no sequence number.
    return Header(stamp=at, frame_id=frame) if ROS2 else Header(seq=seq, stamp=at, frame_id=frame)


def about_z(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def main():
    layout, compression, src, out = sys.argv[1:5]
    with open(src) as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    out = Path(out)
    if ROS2:
        storage = rosbag2.StoragePlugin.SQLITE3 if compression == "sqlite" else rosbag2.StoragePlugin.MCAP
        w = rosbag2.Writer(out, version=9, storage_plugin=storage)
        if compression == "mcap-zstd":
            w.set_compression(rosbag2.CompressionMode.STORAGE, rosbag2.CompressionFormat.ZSTD)
        serialize = ts.serialize_cdr
    else:
        out.unlink(missing_ok=True)
        w = rosbag1.Writer(out)
        if compression != "none":
            w.set_compression({"lz4": w.CompressionFormat.LZ4, "bz2": w.CompressionFormat.BZ2}[compression])
        # Several chunks, so that a reader must walk them all.
        w.chunk_threshold = 64 * 1024
        serialize = ts.serialize_ros1
    with w:
        def conn(topic, name):
            return w.add_connection(topic, T[name].__msgtype__, typestore=ts)

        def put(c, t_rec, msg):
            w.write(c, round(t_rec * 1e9), serialize(msg, c.msgtype))

        if layout == "odometry":
            odo, img = conn("/camera/odom/sample", "nav_msgs/msg/Odometry"), conn("/camera/fisheye1/image_raw", "sensor_msgs/msg/Image")
            Odometry, PWC, TWC = T["nav_msgs/msg/Odometry"], T["geometry_msgs/msg/PoseWithCovariance"], T["geometry_msgs/msg/TwistWithCovariance"]
            Pose, Twist, Image = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Twist"], T["sensor_msgs/msg/Image"]
            zero = Vector3(x=0.0, y=0.0, z=0.0)
            for k, r in enumerate(rows):
                t = EPOCH_S + r["t_s"]
                p = Point(x=r["x_mm"] / 1000, y=r["y_mm"] / 1000, z=0.9)
                q = about_z(r["yaw_rad"])
                cov = np.zeros(36)
                cov[0] = cov[7] = cov[14] = 0.01 * 10 ** (3 - r["confidence"])  # realsense-ros's
                m = Odometry(
                    header=header(k, t), child_frame_id="camera_pose_frame",
                    pose=PWC(pose=Pose(position=p, orientation=q), covariance=cov),
                    twist=TWC(twist=Twist(linear=zero, angular=zero), covariance=np.zeros(36)),
                )
                # Recorded a little after its stamp, as a bag records a message.
                put(odo, t + 0.003, m)
                if k % 20 == 0:
                    im = Image(header=header(k, t, "fisheye"), height=8, width=8, encoding="mono8", is_bigendian=0, step=8, data=np.arange(64, dtype=np.uint8))
                    put(img, t + 0.004, im)
        elif layout == "realsense":
            base = "/device_0/sensor_0/Pose_0/pose"
            tr_c, acc_c, tw_c = conn(f"{base}/transform/data", "geometry_msgs/msg/Transform"), conn(f"{base}/accel/data", "geometry_msgs/msg/Accel"), conn(f"{base}/twist/data", "geometry_msgs/msg/Twist")
            md_c = conn(f"{base}/metadata", "diagnostic_msgs/msg/KeyValue")
            Tr, Accel, Twist, KV = T["geometry_msgs/msg/Transform"], T["geometry_msgs/msg/Accel"], T["geometry_msgs/msg/Twist"], T["diagnostic_msgs/msg/KeyValue"]
            zero = Vector3(x=0.0, y=0.0, z=0.0)
            t0 = rows[0]["t_s"]
            for r in rows:
                # The T265's axes: x right, y up, z backwards (forward = -z, left = -x); its
                # yaw a turn about y.
                yaw = r["yaw_rad"]
                q = Quaternion(x=0.0, y=math.sin(yaw / 2), z=0.0, w=math.cos(yaw / 2))
                v = Vector3(x=-r["y_mm"] / 1000, y=0.9, z=-r["x_mm"] / 1000)
                t = r["t_s"] - t0
                put(tr_c, t, Tr(translation=v, rotation=q))
                put(acc_c, t, Accel(linear=zero, angular=zero))
                put(tw_c, t, Twist(linear=zero, angular=zero))
                put(md_c, t, KV(key="Tracker Confidence", value=str(int(r["confidence"]))))
                put(md_c, t, KV(key="Mapper Confidence", value="0"))
                put(md_c, t, KV(key="frame_timestamp", value=f"{(1.7e12 + t * 1e3).hex()}"))
        elif layout == "point":
            PS = T["geometry_msgs/msg/PointStamped"]
            pos, raw = conn("/uwb/position", "geometry_msgs/msg/PointStamped"), conn("/uwb/raw", "geometry_msgs/msg/PointStamped")
            for k, r in enumerate(rows):
                t = EPOCH_S + r["t_s"]
                p = Point(x=r["x_mm"] / 1000, y=r["y_mm"] / 1000, z=1.0)
                put(pos, t + 0.002, PS(header=header(k, t, "map"), point=p))
                put(raw, t + 0.002, PS(header=header(k, None, "map"), point=p))
        elif layout == "poses":
            PoseStamped, Pose = T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"]
            c = conn("/uwb/pose", "geometry_msgs/msg/PoseStamped")
            for k, r in enumerate(rows):
                t = EPOCH_S + r["t_s"]
                p = Point(x=r["x_mm"] / 1000, y=r["y_mm"] / 1000, z=1.0)
                put(c, t, PoseStamped(header=header(k, t, "map"), pose=Pose(position=p, orientation=about_z(0.0))))
        else:
            sys.exit(f"unknown layout {layout}")


if __name__ == "__main__":
    main()
