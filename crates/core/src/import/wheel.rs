//! Differential-drive wheel odometry dead-reckoned into a VO log (the tuc-labyrinth
//! layout).

use super::records::records_in_order;
use super::{Report, OUT_OF_ORDER};
use crate::error::{quote, Error};
use crate::types::{is_length, p2, VoSample};

/// Differential-drive wheel odometry, one record a line (the tuc-labyrinth layout):
/// whitespace separated `odom2diff t v_right v_left v_y wheelbase …` (m/s, m); other
/// record types (`range2`, …) are skipped. Dead-reckoned into a VO log in its own frame:
/// the first record at (0, 0) heading along x, then between two records the mean of their
/// forward speeds (v_right + v_left) / 2 and lateral speeds v_y, turned by the mean
/// heading over the step, with the turn rate (v_right − v_left) / wheelbase. Times stay on
/// the log's clock. The VO is then as good as the wheels: place it in the world with
/// `vo_frame = "estimate"` (a fit to the UWB) or a plan whose first stop is the start.
pub fn wheel_odometry(file: &str, text: &str) -> Result<(Vec<VoSample>, Report), Error> {
    let mut report = Report::default();
    let mut out: Vec<VoSample> = Vec::new();
    // The previous record: time, forward and lateral speed (mm/s), turn rate (rad/s).
    let mut prev: Option<(f64, f64, f64, f64)> = None;
    let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
    for (rec, kept) in records_in_order(file, text, "odom2diff") {
        report.rows += 1;
        rec.expect(6, "odom2diff t v_right v_left v_y wheelbase")?;
        let num = |i| rec.num(i);
        let (t, vr, vl, vy, base) = (num(1)?, num(2)?, num(3)?, num(4)?, num(5)?);
        if base <= 0.0 {
            let found = quote(rec.fields[5].1);
            return Err(rec.error(
                5,
                format!("expected a positive wheelbase (m), found {found}"),
            ));
        }
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        let now = (t, 500.0 * (vr + vl), 1000.0 * vy, (vr - vl) / base);
        if let Some((t0, v0, l0, w0)) = prev {
            let dt = t - t0;
            let (v, lat, w) = ((v0 + now.1) / 2.0, (l0 + now.2) / 2.0, (w0 + now.3) / 2.0);
            let (s, c) = (yaw + w * dt / 2.0).sin_cos();
            x += (v * c - lat * s) * dt;
            y += (v * s + lat * c) * dt;
            yaw = crate::ekf::wrap_angle(yaw + w * dt);
        }
        if !(is_length(x) && is_length(y) && yaw.is_finite()) {
            return Err(rec.error(
                0,
                "expected speeds whose integral stays within ±1e15 mm, found an overflow".into(),
            ));
        }
        prev = Some(now);
        out.push(VoSample {
            t_s: t,
            p_vo_mm: p2(x, y),
            z_mm: None,
            yaw_rad: Some(yaw),
            platform_yaw_rad: None,
            reset: None,
            confidence: None,
        });
    }
    report.read_some(file, "odom2diff lines")?;
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_odometry_dead_reckons_a_square_turn() {
        // 1 s straight at 0.4 m/s, then a quarter turn on the spot (wheels ±0.1 m/s,
        // wheelbase 0.2 m: 1 rad/s) for π/2 s, then 1 s straight: (400, 400) mm, heading +y.
        let q = std::f64::consts::FRAC_PI_2;
        let text = format!(
            "range2 0 1 0.01 0 0 1 0\n\
             odom2diff 0 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff 1 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff 1 0.1 -0.1 0 0.2 0 0 0\n\
             odom2diff {} 0.1 -0.1 0 0.2 0 0 0\n\
             odom2diff {} 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff {} 0.4 0.4 0 0.2 0 0 0\n",
            1.0 + q,
            1.0 + q,
            2.0 + q
        );
        let (v, r) = wheel_odometry("o.txt", &text).expect("import");
        assert_eq!((v.len(), r.rows), (6, 6));
        let last = v.last().expect("pose");
        assert!(
            (last.p_vo_mm - p2(400.0, 400.0)).norm() < 1e-6,
            "{}",
            last.p_vo_mm
        );
        assert!((last.yaw_rad.expect("yaw") - q).abs() < 1e-12);
        let e = wheel_odometry("o.txt", &text.replacen("0.2 0 0 0", "0 0 0 0", 1))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("o.txt:2:23:") && e.contains("wheelbase"),
            "{e}"
        );
        let e = wheel_odometry("o.txt", "odom2diff 0 x 0 0 0.2\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("o.txt:1:13:"), "{e}");
        // Finite speeds that carry the robot past any length a sensor gives.
        let e = wheel_odometry(
            "o.txt",
            "odom2diff 0 1e300 1e300 0 0.2\nodom2diff 1 1e300 1e300 0 0.2\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("o.txt:2:1: expected speeds whose integral stays within ±1e15 mm"),
            "{e}"
        );
        assert!(wheel_odometry("o.txt", "range2 0 1 0.01 0 0 1 0\n").is_err());
    }
}
