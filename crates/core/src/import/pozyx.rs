//! The Pozyx tag export (`id;x;y;z;time`) and a recording of the Pozyx MQTT positioning
//! stream: SPEC §13 `import pozyx`.

use std::collections::BTreeMap;

use super::{field_column, in_order, parse_time, Report};
use crate::error::{json_found, json_key_column, quote, Error};
use crate::types::{is_length, p2, UwbSample};

/// A position update of one tag, as read from either Pozyx format.
struct Fix {
    tag: String,
    x: f64,
    y: f64,
    z: Option<f64>,
    t: f64,
}

/// Pozyx tag log, in either of the two forms the Pozyx tools write:
///
/// - the tag export, `id;x;y;z;time`: semicolon-separated, mm, wall-clock time;
/// - the MQTT positioning stream (Pozyx Creator and Enterprise, topic `tags`) as recorded,
///   one packet a line: a JSON array of tag updates `{"tagId", "timestamp" (UNIX s),
///   "success", "data": {"coordinates": {"x", "y", "z"}}}` (mm), as `mosquitto_sub`
///   writes them, with or without a text before the packet (`mosquitto_sub -v`'s topic, a
///   script's "Positioning update:"), or wrapped in `mosquitto_sub -F %J`'s (or `%j`'s)
///   object as its `payload`; an update without a position counted, not read.
///
/// Several tags may share one file. Without `tag`, the tag with most fixes is taken (and
/// named in the report). `t_s` counts from the first fix of the chosen tag. The fewest rows
/// that put the times out of order are dropped and counted
/// ([`keep_in_order`](super::keep_in_order)).
pub fn pozyx(file: &str, text: &str, tag: Option<&str>) -> Result<(Vec<UwbSample>, Report), Error> {
    let mut report = Report::default();
    let first = text
        .lines()
        .map(|l| l.trim().trim_start_matches('\u{feff}'))
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    let fixes = match first {
        Some(l) if !l.contains(';') && text.contains("\"tagId\"") => {
            report.row_name = Some("updates");
            mqtt_fixes(file, text, tag, &mut report)?
        }
        _ => export_fixes(file, text, &mut report)?,
    };
    choose(file, fixes, tag, report)
}

/// The rows of a tag export, `id;x;y;z;time` ([`pozyx`]).
fn export_fixes(file: &str, text: &str, report: &mut Report) -> Result<Vec<Fix>, Error> {
    let mut rows = Vec::new();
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
                        format!("expected {EITHER}, found {}", quote(line)),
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
        rows.push(Fix {
            tag: f[h[0]].to_string(),
            x: num(h[1], "x")?,
            y: num(h[2], "y")?,
            z: Some(num(h[3], "z")?),
            t,
        });
    }
    if header.is_none() {
        return Err(Error::parse(
            file,
            1,
            1,
            format!("expected {EITHER}, found an empty file"),
        ));
    }
    report.rows = rows.len();
    Ok(rows)
}

/// What [`pozyx`] reads, said where a file is neither.
const EITHER: &str =
    "the Pozyx header id;x;y;z;time or the Pozyx MQTT stream's packets ([{\"tagId\": …}])";

/// The reason an update of the MQTT stream without a position is dropped under.
const FAILED: &str = "updates without a position (success false)";

/// The updates of a recorded Pozyx MQTT positioning stream ([`pozyx`]): one packet a
/// line, a JSON array of updates (or one update, the array's brackets left out), from the
/// line's first `[` or `{` on. An update is read by its `tagId` (a string or a number),
/// `timestamp` (UNIX seconds), `success` and `data.coordinates` (`x`, `y` in mm; `z` if a
/// number); its other keys (the tag's sensors, the anchors heard, the metrics) are not
/// read. Updates with `success` false (or none, and no coordinates) hold no position:
/// those of `tag` (or of the tag taken) are dropped and counted, with their `errorCode`s
/// in a note. Lines with no `[` or `{` (a subscriber's own messages) are counted and
/// skipped. A malformed packet, or an update without one of the keys read, is an error at
/// its line and column.
fn mqtt_fixes(
    file: &str,
    text: &str,
    tag: Option<&str>,
    report: &mut Report,
) -> Result<Vec<Fix>, Error> {
    use serde_json::Value;
    let mut fixes = Vec::new();
    // Updates without a position, by tag, and their error codes by tag.
    let mut failed: BTreeMap<String, usize> = BTreeMap::new();
    let mut codes: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    let mut other_lines = (0usize, None);
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim_end().trim_start_matches('\u{feff}');
        let Some(start) = line.find(['[', '{']) else {
            if !line.trim().is_empty() {
                other_lines.0 += 1;
                other_lines.1.get_or_insert((line_no, line));
            }
            continue;
        };
        let lead = line[..start].chars().count();
        let packet = &line[start..];
        let v: Value = serde_json::from_str(packet).map_err(|e| {
            let why = if e.is_eof() {
                "the line ends inside it (cut off, or a packet over several lines?)".to_string()
            } else {
                crate::error::json_error_text(&e)
            };
            Error::parse(
                file,
                line_no,
                lead + e.column().max(1),
                format!("expected a Pozyx MQTT packet, one a line: {why}"),
            )
        })?;
        // `mosquitto_sub -F %J` (or `%j`) wraps each packet in an object of the message's
        // topic, time and so on, the packet under `payload` (as JSON, or as its text).
        let v = match v {
            Value::Object(mut o) if !o.contains_key("tagId") && o.contains_key("payload") => {
                match o.remove("payload") {
                    Some(Value::String(text)) => serde_json::from_str(&text).map_err(|e| {
                        Error::parse(
                            file,
                            line_no,
                            json_key_column(lead, packet, "payload"),
                            format!(
                                "key payload: expected a Pozyx MQTT packet, found text that is \
                                     not one: {}",
                                crate::error::json_error_text(&e)
                            ),
                        )
                    })?,
                    Some(p) => p,
                    None => Value::Null,
                }
            }
            v => v,
        };
        let updates = match v {
            Value::Array(a) => a,
            o @ Value::Object(_) => vec![o],
            other => {
                return Err(Error::parse(
                    file,
                    line_no,
                    lead + 1,
                    format!(
                        "expected a JSON array of tag updates, found {}",
                        quote(&other.to_string())
                    ),
                ))
            }
        };
        let at = |key: &str| json_key_column(lead, packet, key);
        let found = json_found;
        for u in &updates {
            let Some(o) = u.as_object() else {
                return Err(Error::parse(
                    file,
                    line_no,
                    lead + 1,
                    format!(
                        "expected a tag update (a JSON object), found {}",
                        found(Some(u))
                    ),
                ));
            };
            let id = match o.get("tagId") {
                Some(Value::String(s)) => s.clone(),
                Some(Value::Number(n)) => n.to_string(),
                v => {
                    return Err(Error::parse(
                        file,
                        line_no,
                        at("tagId"),
                        format!("key tagId: expected the tag's id, found {}", found(v)),
                    ))
                }
            };
            let coordinates = o
                .get("data")
                .and_then(|d| d.get("coordinates"))
                .filter(|c| !c.is_null());
            let success = match o.get("success") {
                Some(Value::Bool(b)) => *b,
                Some(Value::String(s)) if s.eq_ignore_ascii_case("true") => true,
                Some(Value::String(s)) if s.eq_ignore_ascii_case("false") => false,
                None => coordinates.is_some(),
                v => {
                    return Err(Error::parse(
                        file,
                        line_no,
                        at("success"),
                        format!("key success: expected true or false, found {}", found(v)),
                    ))
                }
            };
            let t = o
                .get("timestamp")
                .and_then(Value::as_f64)
                .filter(|t| t.is_finite());
            let Some(t) = t else {
                return Err(Error::parse(
                    file,
                    line_no,
                    at("timestamp"),
                    format!(
                        "key timestamp: expected the time in UNIX seconds, found {}",
                        found(o.get("timestamp"))
                    ),
                ));
            };
            if !success {
                *failed.entry(id.clone()).or_default() += 1;
                if let Some(c) = o.get("errorCode").filter(|c| !c.is_null()) {
                    let c = c.as_str().map_or_else(|| c.to_string(), str::to_string);
                    *codes.entry(id).or_default().entry(c).or_default() += 1;
                }
                continue;
            }
            let Some(c) = coordinates else {
                return Err(Error::parse(
                    file,
                    line_no,
                    at("data"),
                    "key data.coordinates: expected the position of an update whose success \
                     is true, found nothing",
                ));
            };
            let num = |name: &str| -> Result<Option<f64>, Error> {
                let v = c.get(name).filter(|v| !v.is_null());
                let fail = |message| Error::parse(file, line_no, at("coordinates"), message);
                match v.map(|v| v.as_f64().filter(|x| x.is_finite())) {
                    None => Ok(None),
                    Some(Some(x)) if !is_length(x) => Err(fail(crate::csv::beyond_bound(
                        &format!("data.coordinates.{name}"),
                        &x.to_string(),
                    ))),
                    Some(Some(x)) => Ok(Some(x)),
                    Some(None) => Err(fail(format!(
                        "key data.coordinates.{name}: expected a finite number (mm), found {}",
                        found(v)
                    ))),
                }
            };
            let need = |name: &str| {
                num(name)?.ok_or_else(|| {
                    Error::parse(
                        file,
                        line_no,
                        at("coordinates"),
                        format!(
                            "key data.coordinates.{name}: expected a number (mm), found nothing"
                        ),
                    )
                })
            };
            fixes.push(Fix {
                tag: id,
                x: need("x")?,
                y: need("y")?,
                z: num("z")?,
                t,
            });
        }
        report.rows += updates.len();
    }
    if let (n, Some((line_no, line))) = other_lines {
        report.notes.push(format!(
            "{} holding no packet skipped (the first, line {line_no}: {})",
            crate::error::counted(n, "lines"),
            quote(line)
        ));
    }
    if fixes.is_empty() {
        let n: usize = failed.values().sum();
        return Err(Error::parse(
            file,
            1,
            1,
            format!(
                "expected a Pozyx update with a position, found none ({} without one)",
                crate::error::counted(n, "updates")
            ),
        ));
    }
    // The tag whose failures count: the one asked for, else the one `choose` will take.
    let counts = tag_counts(&fixes);
    let mine = match tag {
        Some(t) => {
            if !counts.contains_key(t) && failed.contains_key(t) {
                return Err(Error::Invalid(format!(
                    "{file}: tag {} has no update with a position ({} without one)",
                    quote(t),
                    crate::error::counted(failed[t], "updates")
                )));
            }
            t
        }
        None => most(&counts).map_or("", |(t, _)| t),
    };
    for (id, n) in &failed {
        if id == mine {
            report.add(FAILED, *n);
            if let Some(c) = codes.get(id) {
                let list: Vec<String> = c.iter().map(|(c, n)| format!("{c} {n}")).collect();
                report.notes.push(format!(
                    "tag {id}: updates without a position by errorCode: {}",
                    list.join(", ")
                ));
            }
        } else {
            report.add(&format!("updates of other tag {id}"), *n);
        }
    }
    Ok(fixes)
}

/// The fixes of each tag.
fn tag_counts(fixes: &[Fix]) -> BTreeMap<&str, usize> {
    let mut counts = BTreeMap::new();
    for f in fixes {
        *counts.entry(f.tag.as_str()).or_default() += 1;
    }
    counts
}

/// The tag of most fixes, and how many (of those tied, the last by name).
fn most<'a>(counts: &BTreeMap<&'a str, usize>) -> Option<(&'a str, usize)> {
    counts.iter().map(|(&t, &n)| (t, n)).max_by_key(|&(_, n)| n)
}

/// The samples of `tag` (or of the tag of most fixes) among `fixes`, in order from their
/// first ([`pozyx`]); the fixes of the other tags are counted as rows (or the report's
/// [`row_name`](Report::row_name)) of other tags.
fn choose(
    file: &str,
    fixes: Vec<Fix>,
    tag: Option<&str>,
    mut report: Report,
) -> Result<(Vec<UwbSample>, Report), Error> {
    let unit = report.row_name.unwrap_or("rows");
    let counts = tag_counts(&fixes);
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
            let (best, n) =
                most(&counts).ok_or_else(|| Error::parse(file, 2, 1, crate::csv::NO_DATA_ROWS))?;
            if counts.len() > 1 {
                report.notes.push(format!(
                    "{} tags in the file; took {best} ({}); choose with --tag",
                    counts.len(),
                    crate::error::counted(n, unit)
                ));
            }
            best.to_string()
        }
    };
    for (id, n) in &counts {
        if *id != chosen {
            report.add(&format!("{unit} of other tag {id}"), *n);
        }
    }
    let mine = fixes.iter().filter(|f| f.tag == chosen).collect();
    let mut out = Vec::new();
    let mut t0 = None;
    for f in in_order(mine, |f| f.t, &mut report) {
        let base = *t0.get_or_insert(f.t);
        report.t0_abs = Some(base);
        out.push(UwbSample {
            t_s: f.t - base,
            p_world_mm: p2(f.x, f.y),
            z_mm: f.z,
            quality: None,
        });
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

    /// One update of the MQTT positioning stream, laid out as Pozyx documents it (the
    /// version, the tag, the time, then the data: the tag's sensors, the anchors heard, the
    /// position and the metrics).
    fn update(tag: &str, t: f64, xyz: Option<(f64, f64, f64)>) -> String {
        let tail = match xyz {
            Some((x, y, z)) => format!(
                "\"coordinates\":{{\"x\":{x},\"y\":{y},\"z\":{z}}},\"metrics\":{{\"latency\":28,\
                 \"rates\":{{\"success\":9.8,\"update\":10.1,\"packetLoss\":0}}}}}},\"success\":true}}"
            ),
            None => "\"metrics\":{\"latency\":31}},\"success\":false,\"errorCode\":\"E1\"}"
                .to_string(),
        };
        format!(
            "{{\"version\":\"2.0\",\"tagId\":\"{tag}\",\"timestamp\":{t},\"data\":{{\"tagData\":\
             {{\"blinkIndex\":127,\"acceleration\":{{\"x\":-12,\"y\":69,\"z\":949}}}},\
             \"anchorData\":[{{\"tagId\":\"{tag}\",\"anchorId\":\"28205\",\"rss\":-82.12}}],{tail}"
        )
    }

    /// A recorded MQTT stream: the subscriber's own messages, packets of one update with a
    /// topic or a script's words before them, a failed update, another tag's updates, a
    /// batched packet of two, a number as the tag's id, a time out of order.
    fn recording() -> String {
        let t0 = 1_615_984_968.807_171_8;
        let p = |tag: &str, dt: f64, xyz| update(tag, t0 + dt, xyz);
        [
            "Connection Accepted.".to_string(),
            "Subscribed to topic!".to_string(),
            format!("[{}]", p("30331", 0.0, Some((1995.0, 946.0, 552.0)))),
            format!(
                "tags/30331 [{}]",
                p("30331", 0.1, Some((1981.0, 961.0, 0.0)))
            ),
            format!("[{}]", p("30332", 0.12, Some((5.0, 6.0, 7.0)))),
            format!("Positioning update: [{}]", p("30331", 0.2, None)),
            format!(
                "[{},{}]",
                p("30331", 0.3, Some((2247.5, 926.0, 0.0))),
                p("30331", 0.25, Some((9999.0, 9999.0, 0.0)))
            ),
            String::new(),
            format!("[{}]", p("30331", 0.4, Some((1997.0, 955.0, 0.0))))
                .replace("\"tagId\":\"30331\"", "\"tagId\":30331"),
        ]
        .join("\n")
    }

    #[test]
    fn a_recorded_mqtt_stream_imports_as_the_tag_export_of_the_same_fixes() {
        let (u, r) = pozyx("tags.json", &recording(), None).expect("import");
        let got: Vec<(f64, f64, f64, Option<f64>)> = (u.iter())
            .map(|s| {
                let t = (s.t_s * 1e3).round() / 1e3;
                (t, s.p_world_mm.x, s.p_world_mm.y, s.z_mm)
            })
            .collect();
        assert_eq!(
            got,
            [
                (0.0, 1995.0, 946.0, Some(552.0)),
                (0.1, 1981.0, 961.0, Some(0.0)),
                (0.3, 2247.5, 926.0, Some(0.0)),
                (0.4, 1997.0, 955.0, Some(0.0)),
            ]
        );
        assert_eq!(r.t0_abs, Some(1_615_984_968.807_171_8));
        assert_eq!(r.rows, 7, "updates read, of every tag");
        assert_eq!(
            r.dropped_text(),
            "1 time out of order, 1 update of other tag 30332, \
             1 update without a position (success false)"
        );
        assert_eq!(
            r.notes,
            [
                "2 lines holding no packet skipped (the first, line 1: \"Connection Accepted.\")",
                "tag 30331: updates without a position by errorCode: E1 1",
                "2 tags in the file; took 30331 (5 updates); choose with --tag",
            ]
        );
        // The same fixes as the tag export writes them, wall-clock time to the millisecond.
        let export = "id;x;y;z;time\n30331;1995;946;552;2021-03-17 12:42:48.807\n\
                      30331;1981;961;0;2021-03-17 12:42:48.907\n\
                      30331;2247.5;926;0;2021-03-17 12:42:49.107\n\
                      30331;1997;955;0;2021-03-17 12:42:49.207\n";
        let (e, _) = pozyx("p.csv", export, None).expect("export");
        assert_eq!(e.len(), u.len());
        for (a, b) in e.iter().zip(&u) {
            assert!((a.t_s - b.t_s).abs() < 1e-3, "{} {}", a.t_s, b.t_s);
            assert_eq!((a.p_world_mm, a.z_mm), (b.p_world_mm, b.z_mm));
        }
        let (other, r) = pozyx("tags.json", &recording(), Some("30332")).expect("other tag");
        assert_eq!(other.len(), 1);
        assert_eq!(
            r.dropped_text(),
            "6 updates of other tag 30331",
            "its fixes and its failure"
        );
    }

    #[test]
    fn mosquitto_subs_json_output_reads_as_the_packets_it_wraps() {
        let u = update("7", 1.5e9, Some((1.0, 2.0, 3.0)));
        let v = update("7", 1.5e9 + 0.1, Some((4.0, 5.0, 6.0)));
        // `-F %J`: the packet as JSON; `-F %j`: the packet as a string.
        let text = format!(
            "{{\"tst\":\"2026-12-18T10:00:00.000000Z+0000\",\"topic\":\"tags\",\"qos\":0,\
             \"retain\":0,\"payloadlen\":300,\"payload\":[{u}]}}\n\
             {{\"tst\":\"2026-12-18T10:00:00.100000Z+0000\",\"topic\":\"tags\",\"qos\":0,\
             \"retain\":0,\"payloadlen\":300,\"payload\":{}}}\n",
            serde_json::Value::String(format!("[{v}]"))
        );
        let (s, r) = pozyx("sub.json", &text, None).expect("import");
        assert_eq!(s.len(), 2, "{r:?}");
        assert_eq!(s[1].p_world_mm, p2(4.0, 5.0));
        // A payload whose text is no packet (here, one bracket too many).
        let bad = text.replace("\"payload\":\"[", "\"payload\":\"[[");
        assert_ne!(bad, text);
        let e = pozyx("sub.json", &bad, None).unwrap_err().to_string();
        assert!(
            e.starts_with("sub.json:2:")
                && e.contains(
                    "key payload: expected a Pozyx MQTT packet, found text that is not one"
                ),
            "{e}"
        );
    }

    #[test]
    fn a_malformed_mqtt_packet_is_refused_at_its_line_and_column() {
        let good = format!("[{}]\n", update("7", 1.5e9, Some((1.0, 2.0, 3.0))));
        let err = |text: &str| pozyx("tags.json", text, None).unwrap_err().to_string();
        let cut = &good[..60];
        assert_eq!(
            err(&format!("{good}{cut}\n")),
            "tags.json:2:60: expected a Pozyx MQTT packet, one a line: the line ends inside it \
             (cut off, or a packet over several lines?)"
        );
        let e = err(&format!("{good}tags/7 {cut}\n"));
        assert!(
            e.starts_with("tags.json:2:67: expected a Pozyx MQTT packet"),
            "{e}"
        );
        let e = err(&good.replace("\"timestamp\":1500000000", "\"timestamp\":\"noon\""));
        assert_eq!(
            e,
            "tags.json:1:31: key timestamp: expected the time in UNIX seconds, found \"noon\""
        );
        let e = err(&good.replace("\"x\":1,", "\"x\":\"1\","));
        assert!(
            e.starts_with("tags.json:1:")
                && e.ends_with(
                    "key data.coordinates.x: expected a finite number (mm), found \"1\""
                ),
            "{e}"
        );
        let e = err(&good.replace("\"y\":2,", ""));
        assert!(
            e.ends_with("key data.coordinates.y: expected a number (mm), found nothing"),
            "{e}"
        );
        let e = err(&good.replace("\"x\":1,", "\"x\":3.4028235e38,"));
        assert!(e.contains("a logger's value for a failed fix?"), "{e}");
        let e = err(&good.replace("\"tagId\":\"7\"", "\"tagId\":null"));
        assert_eq!(
            e,
            "tags.json:1:19: key tagId: expected the tag's id, found null"
        );
        let e = err(&good.replace("\"success\":true", "\"success\":1"));
        assert!(
            e.ends_with("key success: expected true or false, found 1"),
            "{e}"
        );
        let no_position = good.replace(
            &good[good.find("\"coordinates\"").unwrap()..good.find("\"metrics\"").unwrap()],
            "",
        );
        let e = err(&no_position);
        assert!(
            e.contains("key data.coordinates: expected the position"),
            "{e}"
        );
        let e = err("[1, 2]\n\"tagId\"\n");
        assert_eq!(
            e,
            "tags.json:1:1: expected a tag update (a JSON object), found 1"
        );
        // No fix at all, or none of the tag asked for: said, not an empty file written.
        let failed = format!("[{}]\n", update("7", 1.5e9, None));
        assert_eq!(
            err(&failed),
            "tags.json:1:1: expected a Pozyx update with a position, found none \
             (1 update without one)"
        );
        let both = format!("{good}[{}]\n", update("8", 1.5e9, None));
        assert_eq!(
            pozyx("tags.json", &both, Some("8"))
                .unwrap_err()
                .to_string(),
            "tags.json: tag \"8\" has no update with a position (1 update without one)"
        );
        // Neither form: both are named.
        let e = pozyx("p.txt", "hello\n", None).unwrap_err().to_string();
        assert_eq!(
            e,
            "p.txt:1:1: expected the Pozyx header id;x;y;z;time or the Pozyx MQTT stream's \
             packets ([{\"tagId\": …}]), found \"hello\""
        );
    }
}
