//! The Pozyx tag export (`id;x;y;z;time`): SPEC §13 `import pozyx`.

use std::collections::BTreeMap;

use super::{field_column, in_order, parse_time, Report};
use crate::error::{quote, Error};
use crate::types::{is_length, p2, UwbSample};

/// Pozyx tag log as the Pozyx tools export it: `id;x;y;z;time`, semicolon-separated, mm,
/// wall-clock time, several tags in one file. Without `tag`, the tag with most rows is taken
/// (and named in the report). `t_s` counts from the first record of the chosen tag. The
/// fewest rows that put the times out of order are dropped and counted
/// ([`keep_in_order`](super::keep_in_order)).
pub fn pozyx(file: &str, text: &str, tag: Option<&str>) -> Result<(Vec<UwbSample>, Report), Error> {
    let mut rows: Vec<(String, f64, f64, f64, f64, usize)> = Vec::new();
    let mut header = None;
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim().trim_start_matches('\u{feff}');
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split(';').map(str::trim).collect();
        let Some(h) = &header else {
            let names: Vec<String> = f.iter().map(|s| s.to_ascii_lowercase()).collect();
            let find = |n: &str| names.iter().position(|x| x == n);
            match (find("id"), find("x"), find("y"), find("z"), find("time")) {
                (Some(i), Some(x), Some(y), Some(z), Some(t)) => header = Some([i, x, y, z, t]),
                _ => {
                    return Err(Error::parse(
                        file,
                        line_no,
                        1,
                        format!(
                            "expected the Pozyx header id;x;y;z;time, found {}",
                            quote(line)
                        ),
                    ))
                }
            }
            continue;
        };
        let col = |i: usize| field_column(line, ';', i);
        let width = h.iter().max().copied().unwrap_or(0) + 1;
        if f.len() < width {
            return Err(Error::parse(
                file,
                line_no,
                line.chars().count() + 1,
                format!(
                    "expected {width} fields separated by ';', found {}",
                    f.len()
                ),
            ));
        }
        // Pozyx lengths are in mm; past the readers' bound is refused as they refuse it.
        let num = |i: usize, name: &str| -> Result<f64, Error> {
            let v = f[i].parse::<f64>().ok().filter(|v| v.is_finite());
            let fail = |message| Error::parse(file, line_no, col(i), message);
            match v {
                Some(v) if !is_length(v) => Err(fail(crate::csv::beyond_bound(name, f[i]))),
                Some(v) => Ok(v),
                None => Err(fail(format!(
                    "column {name}: expected a finite number, found {}",
                    quote(f[i])
                ))),
            }
        };
        let t = parse_time(f[h[4]]).ok_or_else(|| {
            Error::parse(
                file,
                line_no,
                col(h[4]),
                format!(
                    "column time: expected YYYY-MM-DD HH:MM:SS.fff, found {}",
                    quote(f[h[4]])
                ),
            )
        })?;
        rows.push((
            f[h[0]].to_string(),
            num(h[1], "x")?,
            num(h[2], "y")?,
            num(h[3], "z")?,
            t,
            line_no,
        ));
    }
    if header.is_none() {
        return Err(Error::parse(
            file,
            1,
            1,
            "expected the Pozyx header id;x;y;z;time, found an empty file",
        ));
    }
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        *counts.entry(r.0.as_str()).or_default() += 1;
    }
    let mut report = Report {
        rows: rows.len(),
        ..Report::default()
    };
    let chosen = match tag {
        Some(t) => {
            if !counts.contains_key(t) {
                let known: Vec<&str> = counts.keys().copied().collect();
                return Err(Error::Invalid(format!(
                    "{file}: tag {} not found; the file has {}",
                    quote(t),
                    known.join(", ")
                )));
            }
            t.to_string()
        }
        None => {
            let best = counts
                .iter()
                .max_by_key(|(_, &n)| n)
                .map(|(t, _)| t.to_string());
            let best = best.ok_or_else(|| Error::parse(file, 2, 1, crate::csv::NO_DATA_ROWS))?;
            if counts.len() > 1 {
                report.notes.push(format!(
                    "{} tags in the file; took {best} ({} rows); choose with --tag",
                    counts.len(),
                    counts[best.as_str()]
                ));
            }
            best
        }
    };
    let mine = rows.iter().filter(|r| r.0 == chosen).collect();
    let mut out = Vec::new();
    let mut t0 = None;
    for (_, x, y, z, t, _) in in_order(mine, |r| r.4, &mut report) {
        let base = *t0.get_or_insert(*t);
        report.t0_abs = Some(base);
        out.push(UwbSample {
            t_s: t - base,
            p_world_mm: p2(*x, *y),
            z_mm: Some(*z),
            quality: None,
        });
    }
    for (id, n) in &counts {
        if *id != chosen {
            report.add(&format!("rows of other tag {id}"), *n);
        }
    }
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Real lines from ../shared/data/sdu-pozyx-occupant/raw_uwbtags.csv (CC BY 4.0).
    const POZYX: &str = "id;x;y;z;time\n0x6733;1995;946;552;2019-05-16 10:24:06.577\n0x6733;1981;961;0;2019-05-16 10:24:06.685\n0x6733;2247;926;0;2019-05-16 10:24:07.057\n0x6733;1997;955;0;2019-05-16 10:24:07.237\n";

    #[test]
    fn pozyx_real_lines_and_corrupt_variants() {
        let (u, r) = pozyx("p.csv", POZYX, None).expect("import");
        assert_eq!(u.len(), 4);
        assert_eq!(u[0].t_s, 0.0);
        assert!((u[2].t_s - 0.48).abs() < 1e-6);
        assert_eq!(u[1].p_world_mm, p2(1981.0, 961.0));
        assert_eq!(r.n_dropped(), 0);
        let two = format!("{POZYX}0x1111;1;2;3;2019-05-16 10:24:08.000\n");
        let (u, r) = pozyx("p.csv", &two, None).expect("import");
        assert_eq!(u.len(), 4);
        assert!(r.notes[0].contains("2 tags"), "{:?}", r.notes);
        assert_eq!(
            pozyx("p.csv", &two, Some("0x1111")).expect("tag").0.len(),
            1
        );
        assert!(pozyx("p.csv", &two, Some("0x9"))
            .unwrap_err()
            .to_string()
            .contains("0x1111"));
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;19x5;946;552;2019-05-16 10:24:06.577\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "p.csv:2:8: column x: expected a finite number, found \"19x5\""
        );
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;1995;946;552;16/05/2019\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p.csv:2:21: column time"), "{e}");
        // A logger's number for a failed fix is refused where it stands, not written on.
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;1995;3.4028235e38;552;2019-05-16 10:24:06.577\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "p.csv:2:13: column y: expected a length within ±1e15 mm, found \"3.4028235e38\" \
             (a logger's value for a failed fix?)"
        );
        let e = pozyx("p.csv", "id,x,y,z,time\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:1:1: expected the Pozyx header"), "{e}");
        let e = pozyx("p.csv", "id;x;y;z;time\n0x6733;1995;946\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:2:"), "{e}");
        let back = "id;x;y;z;time\n0x6733;1;1;0;2019-05-16 10:24:07.000\n0x6733;2;2;0;2019-05-16 10:24:06.000\n";
        let (u, r) = pozyx("p.csv", back, None).expect("import");
        assert_eq!((u.len(), r.n_dropped()), (1, 1));
    }
}
