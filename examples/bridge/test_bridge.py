"""Tests of the bridge's record building, without either device library."""
import json
import math
import sys
import time
import unittest

import scfuse_bridge as b


def quat_yaw_about_up(angle):
    """A T265 rotation about its y (up) axis by `angle` (w, x, y, z)."""
    return (math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0)


class BridgeTest(unittest.TestCase):
    def test_device_libraries_are_not_imported(self):
        self.assertNotIn("pypozyx", sys.modules)
        self.assertNotIn("pyrealsense2", sys.modules)
        self.assertNotIn("paho", sys.modules)

    def test_mqtt_packets_become_uwb_records_on_this_clock(self):
        def update(tag, ts, xyz, latency=20):
            u = {"version": "2.0", "tagId": tag, "timestamp": ts, "success": xyz is not None,
                 "data": {"metrics": {"latency": latency}}}
            if xyz is not None:
                u["data"]["coordinates"] = dict(zip("xyz", xyz))
            return u

        said = []
        m = b.MqttTag(said=said.append)
        # The first tag heard is taken, and said once; the gateway's latency is taken off.
        r = m.records(json.dumps([update("30331", 1.6e9, (1995, 946, 552))]).encode(), 100.0)
        self.assertEqual(r, [b.uwb_record(99.98, 1995, 946, 552)])
        self.assertEqual(len(said), 1)
        self.assertIn("30331", said[0])
        # Another tag, a failed update, a position that is no number: no record.
        self.assertEqual(m.records(json.dumps([update("7", 1.6e9, (1, 2, 3))]), 100.1), [])
        self.assertEqual(m.records(json.dumps([update("30331", 1.6e9 + 0.1, None)]), 100.1), [])
        bad = update("30331", 1.6e9, (1, 2, 3))
        bad["data"]["coordinates"]["x"] = None
        self.assertEqual(m.records(json.dumps([bad]), 100.1), [])
        # A batched packet keeps its updates' spacing, the newest at the arrival less latency;
        # a numeric tagId is the same tag, and z may be absent.
        batch = [update(30331, 1.6e9 + 0.2, (1, 2)), update("30331", 1.6e9 + 0.3, (3, 4), latency=0)]
        r = m.records(json.dumps(batch), 101.0)
        self.assertEqual([x["x_mm"] for x in r], [1.0, 3.0])
        self.assertAlmostEqual(r[0]["t_s"], 100.98 - 0.1, places=6)
        self.assertAlmostEqual(r[1]["t_s"], 101.0, places=6)
        self.assertNotIn("z_mm", r[0])
        self.assertEqual(len(said), 1)
        # A tag asked for is the one read; one update without the array's brackets reads too.
        m = b.MqttTag(tag="7")
        self.assertEqual(len(m.records(json.dumps(update("7", 1.6e9, (1, 2, 3))), 5.0)), 1)
        with self.assertRaises(ValueError):
            m.records(b"[{", 5.0)

    def test_uwb_record(self):
        r = b.uwb_record(1.5, 1000, 2000.5, 950)
        self.assertEqual(r, {"sensor": "uwb", "t_s": 1.5, "x_mm": 1000.0, "y_mm": 2000.5, "z_mm": 950.0})

    def test_t265_axes_to_planar(self):
        # 1 m forward (-z), 0.5 m right (+x), 0.2 m up (+y), no rotation.
        x, y, z, yaw = b.t265_planar((0.5, 0.2, -1.0), (1.0, 0.0, 0.0, 0.0))
        self.assertAlmostEqual(x, 1000.0)
        self.assertAlmostEqual(y, -500.0)
        self.assertAlmostEqual(z, 200.0)
        self.assertAlmostEqual(yaw, 0.0)
        # Turning left (counter-clockwise seen from above) by 30 degrees.
        _, _, _, yaw = b.t265_planar((0, 0, 0), quat_yaw_about_up(math.radians(30)))
        self.assertAlmostEqual(yaw, math.radians(30))

    def test_relocalisation_jumps_start_a_new_session(self):
        vo = b.VoRecorder(reset=0)
        q = (1.0, 0.0, 0.0, 0.0)
        r0 = vo.record(0.000, (0.0, 0, 0.0), q, 3)
        r1 = vo.record(0.005, (0.0, 0, -0.002), q, 3)
        r2 = vo.record(0.010, (0.8, 0, -0.9), q, 1)
        self.assertEqual((r0["reset"], r1["reset"], r2["reset"]), (0, 0, 1))
        vo.rebooted()
        self.assertEqual(vo.record(2.0, (0, 0, 0), q, 3)["reset"], 2)
        self.assertEqual(r2["confidence"], 1)

    def test_a_bridge_started_again_starts_a_new_session(self):
        # Two starts of the bridge, each opening the T265 at (0, 0) with no relocalisation:
        # their records must differ in `reset`, or scfuse takes the second frame for the first.
        q = (1.0, 0.0, 0.0, 0.0)
        first = b.VoRecorder().record(0.0, (0.0, 0.0, 0.0), q, 3)
        time.sleep(0.002)
        again = b.VoRecorder().record(5.0, (0.0, 0.0, 0.0), q, 3)
        self.assertNotEqual(first["reset"], again["reset"])
        # And a relocalisation or a restart of the pose stream within one start moves it on
        # from its own start.
        vo = b.VoRecorder()
        start = vo.reset
        vo.rebooted()
        self.assertEqual(vo.record(6.0, (0, 0, 0), q, 3)["reset"], start + 1)
        # An integer JSON carries exactly (scfuse reads it as a 64-bit integer).
        self.assertLess(start, 2**53)
        self.assertEqual(json.loads(b.encode(first))["reset"], first["reset"])

    def test_datagrams_are_spec_records(self):
        d = b.encode(b.VoRecorder().record(3.25, (0.1, 0.0, -0.2), (1.0, 0, 0, 0), 2))
        rec = json.loads(d)
        self.assertEqual(rec["sensor"], "vo")
        for k in ("t_s", "x_mm", "y_mm", "yaw_rad", "reset", "confidence"):
            self.assertIn(k, rec)
        self.assertNotIn(b"\n", d)


if __name__ == "__main__":
    unittest.main()
