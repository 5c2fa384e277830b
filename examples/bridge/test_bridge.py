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
