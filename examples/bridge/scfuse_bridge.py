#!/usr/bin/env python3
"""Reads a Pozyx tag and a RealSense T265 and sends their samples to `scfuse stream` over UDP.

    python3 scfuse_bridge.py --udp 127.0.0.1:9870 --pozyx /dev/ttyACM1 &
    scfuse stream --plan plan.csv --listen 127.0.0.1:9870 --mavlink serial:/dev/ttyACM0:57600 \
        --vo-frame session --on-restart "kill -USR1 $!"

The tag is read over USB (`--pozyx PORT`, a Pozyx Creator tag by `pypozyx`), or from the
MQTT positioning stream of a Pozyx gateway or server (`--pozyx-mqtt HOST[:PORT]`, topic
`tags`, by `paho-mqtt`; `--tag ID` picks the drone's tag, else the first heard is taken
and said on stderr).

SIGUSR1 restarts the T265's pose stream (its pose starts again at (0, 0), in the frame of
the drone's heading then): the VO reboot of the paper, which scfuse asks for with
`vo_restart` and `--on-restart`. The records after it carry the next `reset`.

Needs `pypozyx` (or `paho-mqtt`, 1.x or 2.x) for the tag and `pyrealsense2==2.53.1.*` for
the T265 (T265 support was removed from later librealsense releases). Each is imported only
when its device is opened, so the record-building functions below run (and are tested)
without them.

One record per datagram, as JSON (SPEC §13):
    {"sensor":"uwb","t_s":..,"x_mm":..,"y_mm":..,"z_mm":..}
    {"sensor":"vo","t_s":..,"x_mm":..,"y_mm":..,"z_mm":..,"yaw_rad":..,"confidence":..,"reset":..}
Both sensors are stamped with this computer's monotonic clock, so they share one time base.

`reset` starts at a value of its own at every start of the bridge (`boot_session`): a
bridge started again by its service manager opens the T265 again, at (0, 0) in a new
frame, and scfuse must see a new VO session there (SPEC §3: any change of `reset`).
"""
import argparse
import json
import math
import signal
import socket
import threading
import time

#: A jump of the T265 pose larger than this between two samples (m) is a relocalisation:
#: the pose frame changed, so the record starts a new VO session (`reset` + 1).
RELOCALISATION_JUMP_M = 0.25


def uwb_record(t_s, x_mm, y_mm, z_mm=None):
    """A UWB record from a Pozyx position (mm, in the anchors' frame)."""
    rec = {"sensor": "uwb", "t_s": float(t_s), "x_mm": float(x_mm), "y_mm": float(y_mm)}
    if z_mm is not None:
        rec["z_mm"] = float(z_mm)
    return rec


class MqttTag:
    """UWB records from the packets of the Pozyx MQTT positioning stream.

    A packet is a JSON array of tag updates (`tagId`, `timestamp` in UNIX s, `success`,
    `data.coordinates` in mm, `data.metrics.latency` in ms), as `scfuse import pozyx` reads
    a recording of them. Only updates of `tag` with a position become records; without a
    tag, the first tag heard is taken (`self.tag`, said once by `said`).

    The records are stamped on this computer's monotonic clock, as the T265's are, not
    with the gateway's `timestamp`, whose clock need not be this one's: a fix is stamped
    with the packet's arrival less the gateway's latency, and the updates of a batched
    packet keep their spacing by their `timestamp`s, the newest at the arrival.
    """

    def __init__(self, tag=None, said=None):
        self.tag = None if tag is None else str(tag)
        self.said = said or (lambda _msg: None)

    def records(self, payload, arrival_s):
        """The records of one packet (bytes or str) received at `arrival_s`."""
        packet = json.loads(payload)
        updates = packet if isinstance(packet, list) else [packet]
        updates = [u for u in updates if isinstance(u, dict)]
        if self.tag is None:
            for u in updates:
                if "tagId" in u:
                    self.tag = str(u["tagId"])
                    self.said(f"scfuse_bridge: taking tag {self.tag}, the first heard; choose with --tag")
                    break
        mine = []
        for u in updates:
            c = (u.get("data") or {}).get("coordinates")
            ok = u.get("success") in (True, "true", "True")
            if str(u.get("tagId")) != self.tag or not ok or not isinstance(c, dict):
                continue
            if not all(isinstance(c.get(k), (int, float)) for k in ("x", "y")):
                continue
            mine.append(u)
        if not mine:
            return []
        stamps = [u.get("timestamp") for u in mine]
        newest = max((t for t in stamps if isinstance(t, (int, float))), default=None)
        out = []
        for u, stamp in zip(mine, stamps):
            latency = ((u.get("data") or {}).get("metrics") or {}).get("latency")
            t = arrival_s - (latency / 1000.0 if isinstance(latency, (int, float)) else 0.0)
            if newest is not None and isinstance(stamp, (int, float)):
                t -= newest - stamp
            c = u["data"]["coordinates"]
            z = c.get("z")
            out.append(uwb_record(t, c["x"], c["y"], z if isinstance(z, (int, float)) else None))
        return out


def t265_planar(translation_m, rotation_wxyz):
    """T265 pose -> planar VO pose: (x_mm, y_mm, z_mm, yaw_rad).

    The T265 frame has x right, y up and z backwards; the planar frame has x forward, y
    left and z up, so forward = -z, left = -x, up = y. The yaw is the heading of the
    camera's forward axis (-z of the body) in that plane.
    """
    tx, ty, tz = translation_m
    w, qx, qy, qz = rotation_wxyz
    # Third column of the rotation matrix: the body z axis in the T265 world frame.
    bz = (2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx), 1 - 2 * (qx * qx + qy * qy))
    fwd_x, fwd_z = -bz[0], -bz[2]
    yaw = math.atan2(-fwd_x, -fwd_z)
    return (-tz * 1000.0, -tx * 1000.0, ty * 1000.0, yaw)


def boot_session():
    """The first `reset` of this start of the bridge: the wall clock in milliseconds.

    A bridge that began at 0 at every start would send a T265 opened again (a restart of
    the bridge's service, a crash) under the `reset` it had before whenever no
    relocalisation had raised it, and scfuse would take the new frame for the old one. Each
    relocalisation or restart of the pose stream adds 1.
    """
    return int(time.time() * 1000)


class VoRecorder:
    """Builds VO records from poses, counting relocalisation jumps as new sessions.

    `planar` maps a pose (translation in m, rotation w, x, y, z) to (x_mm, y_mm, z_mm,
    yaw_rad): the T265's own axes here, ROS axes in the ROS bridge. A jump above `jump_m`
    between two poses is a relocalisation.
    """

    def __init__(self, reset=None, planar=None, jump_m=RELOCALISATION_JUMP_M):
        self.reset = boot_session() if reset is None else reset
        self.planar = planar or t265_planar
        self.jump_m = jump_m
        self._last = None

    def record(self, t_s, translation_m, rotation_wxyz, confidence):
        """The record of a pose; `confidence` None leaves it out."""
        if self._last is not None and math.dist(self._last, translation_m) > self.jump_m:
            self.reset += 1
        self._last = tuple(translation_m)
        x, y, z, yaw = self.planar(translation_m, rotation_wxyz)
        rec = {
            "sensor": "vo", "t_s": float(t_s), "x_mm": x, "y_mm": y, "z_mm": z,
            "yaw_rad": yaw, "reset": self.reset,
        }
        if confidence is not None:
            rec["confidence"] = int(confidence)
        return rec

    def rebooted(self):
        """The T265 was restarted (scfuse asked for it): a new session."""
        self.reset += 1
        self._last = None


def encode(record):
    """One datagram: the record as compact JSON."""
    return json.dumps(record, separators=(",", ":")).encode()


class Sender:
    def __init__(self, addr):
        host, port = addr.rsplit(":", 1)
        self.addr = (host, int(port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, record):
        self.sock.sendto(encode(record), self.addr)


def run_pozyx(port, sender, stop):  # pragma: no cover - needs the device
    import pypozyx  # noqa: PLC0415 - imported only with the device

    tag = pypozyx.PozyxSerial(port)
    pos = pypozyx.Coordinates()
    while not stop.is_set():
        # The ranges of a fix are measured during the call, which takes tens of
        # milliseconds: stamped at its end, every fix would lag by half of it.
        t0 = time.monotonic()
        ok = tag.doPositioning(pos, pypozyx.PozyxConstants.DIMENSION_3D) == pypozyx.POZYX_SUCCESS
        if ok:
            sender.send(uwb_record(0.5 * (t0 + time.monotonic()), pos.x, pos.y, pos.z))


def run_pozyx_mqtt(addr, tag, sender, stop):  # pragma: no cover - needs a Pozyx gateway
    import sys  # noqa: PLC0415

    import paho.mqtt.client as mqtt  # noqa: PLC0415 - imported only with the gateway

    host, _, port = addr.partition(":")
    reader = MqttTag(tag, said=lambda msg: print(msg, file=sys.stderr))

    def on_message(_client, _userdata, msg):
        arrival = time.monotonic()
        try:
            records = reader.records(msg.payload, arrival)
        except ValueError as e:  # not JSON: said, not sent
            print(f"scfuse_bridge: a packet on {msg.topic} is not JSON: {e}", file=sys.stderr)
            return
        for r in records:
            sender.send(r)

    # paho-mqtt 2 asks which callback signatures are used (on_message's is the same in both);
    # paho-mqtt 1 has no such argument.
    api = getattr(mqtt, "CallbackAPIVersion", None)
    client = mqtt.Client(api.VERSION2) if api else mqtt.Client()
    topic = "tags" if tag is None else f"tags/{tag}"

    def on_connect(client, *_):
        # At every connection, so that a broker restarted is subscribed to again (paho
        # reconnects by itself).
        client.subscribe(topic)

    client.on_connect = on_connect
    client.on_message = on_message
    client.connect(host, int(port or 1883))
    client.loop_start()
    try:
        stop.wait()
    finally:
        client.loop_stop()


def run_t265(sender, stop, restart):  # pragma: no cover - needs the device
    import pyrealsense2 as rs  # noqa: PLC0415 - imported only with the device

    pipe = rs.pipeline()
    cfg = rs.config()
    cfg.enable_stream(rs.stream.pose)
    pipe.start(cfg)
    vo = VoRecorder()
    try:
        while not stop.is_set():
            if restart.is_set():
                # The pose starts again at (0, 0): a new session.
                restart.clear()
                pipe.stop()
                pipe.start(cfg)
                vo.rebooted()
            frames = pipe.wait_for_frames()
            pose = frames.get_pose_frame()
            if not pose:
                continue
            d = pose.get_pose_data()
            t, r = d.translation, d.rotation
            sender.send(vo.record(time.monotonic(), (t.x, t.y, t.z), (r.w, r.x, r.y, r.z), d.tracker_confidence))
    finally:
        pipe.stop()


def main():  # pragma: no cover - needs the devices
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--udp", default="127.0.0.1:9870", help="where scfuse stream --listen is")
    ap.add_argument("--pozyx", help="serial port of the Pozyx tag (omit to skip UWB)")
    ap.add_argument("--pozyx-mqtt", metavar="HOST[:PORT]", help="the Pozyx MQTT stream's broker, in place of --pozyx")
    ap.add_argument("--tag", help="with --pozyx-mqtt: the drone's tag id (default: the first heard)")
    ap.add_argument("--no-t265", action="store_true", help="do not open the T265")
    a = ap.parse_args()
    sender = Sender(a.udp)
    stop = threading.Event()
    restart = threading.Event()
    signal.signal(signal.SIGUSR1, lambda *_: restart.set())
    threads = []
    if a.pozyx and a.pozyx_mqtt:
        ap.error("--pozyx and --pozyx-mqtt are two ways to read one tag: give one")
    if a.tag and not a.pozyx_mqtt:
        ap.error("--tag is read with --pozyx-mqtt")
    if a.pozyx:
        threads.append(threading.Thread(target=run_pozyx, args=(a.pozyx, sender, stop), daemon=True))
    if a.pozyx_mqtt:
        threads.append(
            threading.Thread(target=run_pozyx_mqtt, args=(a.pozyx_mqtt, a.tag, sender, stop), daemon=True)
        )
    if not a.no_t265:
        threads.append(threading.Thread(target=run_t265, args=(sender, stop, restart), daemon=True))
    for th in threads:
        th.start()
    try:
        while any(th.is_alive() for th in threads):
            time.sleep(0.5)
    except KeyboardInterrupt:
        stop.set()


if __name__ == "__main__":  # pragma: no cover
    main()
