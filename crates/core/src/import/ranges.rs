//! Raw UWB ranges (SPEC §13 `import ranges`): an anchors file, wide rows (one epoch a row)
//! or sequential records (one range a line), multilaterated with outlier rejection.

use std::collections::BTreeMap;

use super::records::records_in_order;
use super::{keep_in_order, parse_time, refused, without_bom, InvalidOption, Report, OUT_OF_ORDER};
use crate::csv::{read, Kind, Spec};
use crate::error::{quote, Error};
use crate::multilat::{self, Anchor};
use crate::types::{is_length, p2, UwbSample, P2};

/// Anchors file: `id,x_mm,y_mm,z_mm` (any length unit by suffix), one anchor a row.
pub fn anchors(file: &str, text: &str) -> Result<Vec<(String, Anchor)>, Error> {
    const S: [Spec; 4] = [
        Spec::req("id", Kind::Text),
        Spec::req("x", Kind::Length),
        Spec::req("y", Kind::Length),
        Spec::opt("z", Kind::Length),
    ];
    let mut out = Vec::new();
    read(file, text, &S, None, |r| {
        out.push((
            r.text(0).unwrap_or("").to_string(),
            Anchor {
                x: r.req(1)?,
                y: r.req(2)?,
                z: r.num(3)?.unwrap_or(0.0),
            },
        ));
        Ok(())
    })?;
    Ok(out)
}

/// Multilateration with outlier rejection: solve with every range; while the largest range
/// residual exceeds `reject_mm` and more than three ranges remain, drop that range (it is
/// inconsistent with the others) and solve again.
pub fn robust_fix(
    ranges: &mut Vec<(Anchor, f64)>,
    tag_z_mm: f64,
    start: P2,
    reject_mm: f64,
) -> Option<(multilat::Fix, usize)> {
    let mut dropped = 0;
    loop {
        let fix = multilat::solve(ranges, tag_z_mm, start)?;
        if ranges.len() <= 3 {
            return Some((fix, dropped));
        }
        let (worst, resid) = ranges
            .iter()
            .enumerate()
            .map(|(i, &(a, r))| {
                let pred = ((fix.p_mm.x - a.x).powi(2)
                    + (fix.p_mm.y - a.y).powi(2)
                    + (tag_z_mm - a.z).powi(2))
                .sqrt();
                (i, (r - pred).abs())
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if resid <= reject_mm {
            return Some((fix, dropped));
        }
        ranges.swap_remove(worst);
        dropped += 1;
    }
}

/// [`robust_fix`] from `start` (the previous fix), or from the centroid of the ranged
/// anchors when there is none or it fails: a start far from the tag (a bad previous fix)
/// can send Gauss–Newton off the geometry. The rejected ranges and failed fixes are
/// counted in `report`.
fn counted_fix(
    ranges: &mut Vec<(Anchor, f64)>,
    tag_z_mm: f64,
    start: Option<P2>,
    reject_mm: f64,
    report: &mut Report,
) -> Option<multilat::Fix> {
    let from_centroid = |ranges: &mut Vec<(Anchor, f64)>| {
        let c = centroid(ranges.iter().map(|r| &r.0));
        robust_fix(ranges, tag_z_mm, c, reject_mm)
    };
    let fixed = match start {
        Some(p) => robust_fix(ranges, tag_z_mm, p, reject_mm).or_else(|| from_centroid(ranges)),
        None => from_centroid(ranges),
    };
    match fixed {
        Some((fix, dropped)) => {
            report.add("ranges rejected as outliers", dropped);
            Some(fix)
        }
        None => {
            report.drop("no fix (degenerate geometry)");
            None
        }
    }
}

/// Options of the range importers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeOptions {
    /// Tag height (mm); `None`: the mean anchor height (a planar problem).
    pub tag_z_mm: Option<f64>,
    /// Range residual (mm) above which the worst range of a fix is dropped.
    pub reject_mm: f64,
    /// Sequential layout: ranges older than this (s) are not combined.
    pub window_s: f64,
    /// Sequential layout: the time a fix is stamped with.
    pub stamp: RangeStamp,
}

/// The time of a fix combined from ranges taken at different times (the sequential
/// layout).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RangeStamp {
    /// The mean time of the ranges combined: for a tag moving steadily, the time of the
    /// position the fix finds, to first order where the anchors weigh alike. It never
    /// decreases from one fix to the next (each new range, and each range leaving the
    /// window, raises the mean).
    #[default]
    Mean,
    /// The time of the newest range (before session 17): the fix then lags its stamp by
    /// the ranges' mean age, about half a polling cycle.
    Newest,
}

impl Default for RangeOptions {
    fn default() -> Self {
        Self {
            tag_z_mm: None,
            reject_mm: 500.0,
            window_s: 0.6,
            stamp: RangeStamp::Mean,
        }
    }
}

impl RangeOptions {
    /// Checks that a multilateration can run with these options: a finite tag height, a
    /// positive residual limit (an infinite one drops no range) and a positive, finite
    /// window (an infinite one would combine a range with every later one).
    pub fn check(&self) -> Result<(), InvalidOption> {
        if let Some(z) = self.tag_z_mm {
            InvalidOption::unless(z.is_finite(), "tag_z_mm", "a finite number", z)?;
        }
        InvalidOption::unless(
            self.reject_mm > 0.0,
            "reject_mm",
            "a positive number",
            self.reject_mm,
        )?;
        InvalidOption::unless(
            self.window_s > 0.0 && self.window_s.is_finite(),
            "window_s",
            "a positive finite number",
            self.window_s,
        )
    }
}

fn mean_z(a: &[Anchor]) -> f64 {
    a.iter().map(|a| a.z).sum::<f64>() / a.len().max(1) as f64
}

fn centroid<'a>(anchors: impl IntoIterator<Item = &'a Anchor>) -> P2 {
    let (sum, n) = anchors
        .into_iter()
        .fold((P2::zeros(), 0usize), |(s, n), a| (s + p2(a.x, a.y), n + 1));
    sum / n.max(1) as f64
}

/// Wide rows of ranges: a headerless time column, then one range (m) per anchor–tag pair in
/// the order a0-t0, a0-t1, …, a0-t(n−1), a1-t0, … (the cuhksz-trolley layout). Empty cells
/// are missing ranges. Returns the fixes of tag `tag`; each fix's `quality` is its RMS range
/// residual (mm) after outlier rejection.
pub fn ranges_wide(
    file: &str,
    text: &str,
    anchors: &[Anchor],
    n_tags: usize,
    tag: usize,
    opt: &RangeOptions,
) -> Result<(Vec<UwbSample>, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    if tag >= n_tags || n_tags == 0 {
        return Err(Error::Invalid(format!(
            "{file}: tag {tag} out of range (the layout has {n_tags} tags)"
        )));
    }
    let text = without_bom(text);
    let tag_z = opt.tag_z_mm.unwrap_or_else(|| mean_z(anchors));
    let width = 1 + anchors.len() * n_tags;
    let mut report = Report::default();
    let mut out = Vec::new();
    let mut t0 = None;
    let mut last = centroid(anchors);
    // The data rows (line number, text), and their times first, for the rows to keep (a
    // time that does not parse is an error below).
    let rows: Vec<(usize, &str)> = (text.lines().map(str::trim).enumerate())
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .map(|(k, l)| (k + 1, l))
        .collect();
    let times: Vec<f64> = (rows.iter())
        .map(|(_, l)| parse_time(l.split(',').next().unwrap_or_default().trim()))
        .map(|t| t.unwrap_or(f64::NAN))
        .collect();
    let mut ranges = Vec::with_capacity(anchors.len());
    for ((line_no, line), kept) in rows.into_iter().zip(keep_in_order(&times)) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != width {
            return Err(Error::parse(
                file,
                line_no,
                1,
                format!(
                    "expected {width} fields (time and {} ranges), found {}",
                    width - 1,
                    f.len()
                ),
            ));
        }
        report.rows += 1;
        let t = parse_time(f[0]).ok_or_else(|| {
            // A first row that is not one is most likely a header, which this layout has not.
            let hint = if report.rows == 1 {
                " (the wide layout has no header line)"
            } else {
                ""
            };
            Error::parse(
                file,
                line_no,
                1,
                format!("expected a time, found {}{hint}", quote(f[0])),
            )
        })?;
        ranges.clear();
        let mut col = f[0].chars().count() + 2;
        for (i, cell) in f.iter().enumerate().skip(1) {
            let (a, tg) = ((i - 1) / n_tags, (i - 1) % n_tags);
            if tg == tag && !cell.is_empty() {
                let r: f64 = cell
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| {
                        Error::parse(
                            file,
                            line_no,
                            col,
                            format!(
                                "expected a range in m or an empty cell, found {}",
                                quote(cell)
                            ),
                        )
                    })?;
                if !is_length(r * 1000.0) {
                    let name = format!("a{a}-t{tg}");
                    let e = crate::csv::beyond_bound(&name, cell);
                    return Err(Error::parse(file, line_no, col, e));
                }
                ranges.push((anchors[a], r * 1000.0));
            }
            col += cell.chars().count() + 1;
        }
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        if ranges.len() < 3 {
            report.drop("fewer than three ranges");
            continue;
        }
        if let Some(fix) = counted_fix(&mut ranges, tag_z, Some(last), opt.reject_mm, &mut report) {
            last = fix.p_mm;
            let base = *t0.get_or_insert(t);
            report.t0_abs = Some(base);
            out.push(UwbSample {
                t_s: t - base,
                p_world_mm: fix.p_mm,
                z_mm: None,
                quality: Some(fix.rms_residual_mm),
            });
        }
    }
    report.read_some(file, "rows of ranges")?;
    Ok((out, report))
}

/// One range per line, anchors polled in turn (the tuc-labyrinth layout): whitespace
/// separated `range2 t range_m cov anchor_x_m anchor_y_m anchor_id snr`; other record types
/// (`odom2diff`, …) are skipped. At each range, the latest range of every anchor heard in the
/// last `window_s` is combined as if measured at once, and the fix is stamped with the
/// ranges' mean time ([`RangeStamp::Mean`]; stamped with the newest range's time it lags by
/// about half a polling cycle, 0.2–0.3 s on the labyrinth log, which `scfuse inspect` and
/// `fuse`'s delay check read as a UWB delay). (Moving each range's anchor by the
/// velocity of the last two fixes, as an earlier version did, is a feedback loop: on the
/// labyrinth log one bad fix gave a wrong velocity, the next fix was worse, and 140 of the
/// 233 epochs failed while the rest drifted kilometres away. A velocity fitted over the
/// fixes of the last second is stable but did not help there either: 233 mm RMS against
/// 211 mm without it.)
pub fn ranges_sequential(
    file: &str,
    text: &str,
    opt: &RangeOptions,
) -> Result<(Vec<UwbSample>, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    let mut report = Report::default();
    let mut latest: BTreeMap<String, (f64, Anchor, f64)> = BTreeMap::new();
    let mut out: Vec<UwbSample> = Vec::new();
    let tag_z = opt.tag_z_mm.unwrap_or(0.0);
    for (rec, kept) in records_in_order(file, text, "range2") {
        report.rows += 1;
        rec.expect(7, "range2 t range cov x y id")?;
        let (t, r, ax, ay) = (
            rec.num(1)?,
            rec.metres(2, "range")?,
            rec.metres(4, "anchor_x")?,
            rec.metres(5, "anchor_y")?,
        );
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        latest.insert(
            rec.fields[6].1.to_string(),
            (
                t,
                Anchor {
                    x: ax,
                    y: ay,
                    z: tag_z,
                },
                r,
            ),
        );
        latest.retain(|_, v| t - v.0 <= opt.window_s);
        if latest.len() < 3 {
            report.drop("fewer than three recent anchors");
            continue;
        }
        let mut ranges: Vec<(Anchor, f64)> = latest.values().map(|&(_, a, r)| (a, r)).collect();
        let stamp = match opt.stamp {
            // Never before the previous fix: the mean cannot go back, but its rounding
            // could by an ulp.
            RangeStamp::Mean => (latest.values().map(|v| v.0).sum::<f64>() / latest.len() as f64)
                .max(out.last().map_or(f64::NEG_INFINITY, |s| s.t_s)),
            RangeStamp::Newest => t,
        };
        let start = out.last().map(|s| s.p_world_mm);
        if let Some(fix) = counted_fix(&mut ranges, tag_z, start, opt.reject_mm, &mut report) {
            out.push(UwbSample {
                t_s: stamp,
                p_world_mm: fix.p_mm,
                z_mm: None,
                quality: Some(fix.rms_residual_mm),
            });
        }
    }
    report.read_some(file, "range2 lines")?;
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trolley_anchors() -> Vec<Anchor> {
        [
            (-3.4203, 3.0053, 1.0442),
            (0.0016, 3.0110, 1.0446),
            (3.6056, 2.9795, 1.0463),
            (3.6011, -0.0008, 1.0422),
            (3.5674, -3.0087, 1.0443),
            (-0.0072, -2.9652, 1.0444),
            (-3.4673, -2.9587, 1.0445),
            (-3.4858, -0.0098, 1.0457),
        ]
        .iter()
        .map(|&(x, y, z)| Anchor {
            x: x * 1000.0,
            y: y * 1000.0,
            z: z * 1000.0,
        })
        .collect()
    }

    // Real rows of ../shared/data/cuhksz-trolley/Dynamic/UWB_dynamic_exp_mid.csv (MIT).
    const WIDE: &str = "2022-08-15 9:37:27.039,4.09,3.81,4.19,1.46,1.02,1.17,3.72,3.74,3.38,3.99,4.04,4.04,6.04,6.2,6.18,4.9,5.21,5.15,6.18,6.4,6.52,4.36,4.45,4.64\n\
                        2022-08-15 9:37:27.044,4.11,3.81,4.17,1.45,1.03,1.13,3.79,3.75,3.39,4.01,4.05,3.78,6.1,6.16,6.18,4.88,5.18,5.17,6.18,6.4,6.51,4.43,4.41,4.67\n";

    #[test]
    fn wide_ranges_real_rows_and_outliers() {
        let a = trolley_anchors();
        let (u, r) =
            ranges_wide("w.csv", WIDE, &a, 3, 0, &RangeOptions::default()).expect("import");
        assert_eq!(u.len(), 2);
        // The trolley starts near (0.29, 1.86) m (its motion capture).
        assert!(
            (u[0].p_world_mm - p2(290.0, 1860.0)).norm() < 400.0,
            "{}",
            u[0].p_world_mm
        );
        assert!((u[1].t_s - 0.005).abs() < 1e-6);
        assert!(u[0].quality.expect("quality") < 300.0);
        // One range off by 3 m is rejected and the fix stays put.
        let corrupt = WIDE.replacen(",1.46,", ",4.46,", 1);
        let (v, r2) =
            ranges_wide("w.csv", &corrupt, &a, 3, 0, &RangeOptions::default()).expect("import");
        assert!(
            (v[0].p_world_mm - u[0].p_world_mm).norm() < 150.0,
            "{} vs {}",
            v[0].p_world_mm,
            u[0].p_world_mm
        );
        assert!(
            r2.dropped
                .get("ranges rejected as outliers")
                .copied()
                .unwrap_or(0)
                >= 1
        );
        assert_eq!(r.rows, 2);
        let refused = |text: &str| {
            ranges_wide("w.csv", text, &a, 3, 0, &RangeOptions::default())
                .unwrap_err()
                .to_string()
        };
        let e = refused(&WIDE.replacen(",4.09,", ",4.x9,", 1));
        assert!(e.starts_with("w.csv:1:24: expected a range"), "{e}");
        let e = refused("2022-08-15 9:37:27.039,4.09\n");
        assert!(e.contains("expected 25 fields"), "{e}");
        // A logger's number for a failed range is refused at its cell, not multilaterated.
        let e = refused(&WIDE.replacen(",4.09,", ",3.4e38,", 1));
        assert_eq!(
            e,
            "w.csv:1:24: column a0-t0: expected a length within ±1e15 mm, found \"3.4e38\" (a \
             logger's value for a failed fix?)"
        );
        // Missing cells are missing ranges.
        let holes = WIDE.replacen(",4.09,3.81,4.19,", ",,3.81,4.19,", 1);
        assert_eq!(
            ranges_wide("w.csv", &holes, &a, 3, 0, &RangeOptions::default())
                .expect("ok")
                .0
                .len(),
            2
        );
    }

    use crate::import::tests::SEQ;

    #[test]
    fn sequential_ranges_real_lines() {
        let (u, r) = ranges_sequential("s.txt", SEQ, &RangeOptions::default()).expect("import");
        // Fixes from the third range on; the robot starts at (1.652, 2.219) m (its truth).
        assert_eq!(u.len(), 3);
        assert_eq!(r.dropped.get("fewer than three recent anchors"), Some(&2));
        let last = u.last().expect("fix").p_world_mm;
        assert!((last - p2(1652.0, 2219.0)).norm() < 200.0, "{last}");
        let with_range = |range: &str| {
            let text = SEQ.replacen("2.95522014829822", range, 1);
            ranges_sequential("s.txt", &text, &RangeOptions::default())
                .unwrap_err()
                .to_string()
        };
        let e = with_range("x");
        assert!(e.starts_with("s.txt:1:"), "{e}");
        let e = with_range("3.4e38");
        assert!(
            e.starts_with("s.txt:1:26: column range: expected a length within ±1e15 mm"),
            "{e}"
        );
        assert!(ranges_sequential(
            "s.txt",
            "odom2diff 0.1 0 0 0 0.5 0 0 0\n",
            &RangeOptions::default()
        )
        .is_err());
    }

    /// A tag moving at 400 mm/s in a 2.4 m square of four anchors polled in turn every
    /// 0.128 s (the labyrinth's cycle): stamped with the newest range's time, a fix lags
    /// by the ranges' mean age, 0.19 s or 77 mm here; stamped with their mean time it is
    /// much closer to where the tag was at its stamp.
    #[test]
    fn a_sequential_fix_is_stamped_with_the_mean_time_of_its_ranges() {
        let anchors = [(0.0, 0.0), (2.4, 0.0), (2.4, 2.4), (0.0, 2.4)];
        let at = |t: f64| p2(400.0 + 400.0 * t, 1200.0);
        let mut text = String::new();
        for k in 0..40 {
            let t = 0.128 * k as f64;
            let (ax, ay) = anchors[k % 4];
            let r = (at(t) - p2(1000.0 * ax, 1000.0 * ay)).norm() / 1000.0;
            text.push_str(&format!(
                "range2 {t} {r} 0.01 {ax} {ay} {} 0\n",
                105 + k % 4
            ));
        }
        let lag = |stamp| {
            let opt = RangeOptions {
                stamp,
                ..RangeOptions::default()
            };
            let (u, _) = ranges_sequential("s.txt", &text, &opt).expect("import");
            assert!(u.len() > 30 && u.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            // Once four anchors are heard: how far each fix is from the tag at its stamp.
            let e: Vec<f64> = u[2..]
                .iter()
                .map(|f| (f.p_world_mm - at(f.t_s)).norm())
                .collect();
            e.iter().sum::<f64>() / e.len() as f64
        };
        let (mean, newest) = (lag(RangeStamp::Mean), lag(RangeStamp::Newest));
        // 27 against 81 mm: the anchors do not weigh alike in every fix, so the mean time
        // is the fix's time to first order only.
        assert!(
            mean < newest / 2.5,
            "mean-stamped {mean:.1} mm, newest {newest:.1} mm"
        );
        assert!(
            (newest - 76.8).abs() < 15.0,
            "newest-stamped fixes {newest:.1} mm off"
        );
    }
}
