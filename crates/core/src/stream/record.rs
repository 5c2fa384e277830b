//! One record a line (SPEC §13 `scfuse stream`): NDJSON or CSV parsed into a sample
//! without panics, and samples and estimates formatted back as NDJSON.

use serde::Deserialize;

use crate::csv::push_fixed;
use crate::error::quote;
use crate::types::{p2, Estimate, Sample, UwbSample, VoSample};

/// Longest record line (bytes) accepted by default; longer ones are counted and skipped.
pub const MAX_LINE_BYTES: usize = 4096;

#[derive(Deserialize)]
struct Raw {
    sensor: String,
    t_s: f64,
    x_mm: f64,
    y_mm: f64,
    #[serde(default)]
    z_mm: Option<f64>,
    #[serde(default)]
    reset: Option<i64>,
    #[serde(default)]
    confidence: Option<f64>,
    #[serde(default)]
    yaw_rad: Option<f64>,
    #[serde(default)]
    platform_yaw_rad: Option<f64>,
    #[serde(default)]
    quality: Option<f64>,
}

/// What a line holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Line {
    /// A sample.
    Record(Sample),
    /// A blank line, a `#` comment or a CSV header: nothing to do.
    Skip,
}

fn finite(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{name}: expected a finite number"))
    }
}

fn opt_finite(name: &str, v: Option<f64>) -> Result<Option<f64>, String> {
    v.map(|v| finite(name, v)).transpose()
}

/// A length of a record: finite and within [`crate::types::MAX_LENGTH_MM`], as the CSV
/// readers hold a log's.
fn length(name: &str, v: f64) -> Result<f64, String> {
    let v = finite(name, v)?;
    if crate::types::is_length(v) {
        Ok(v)
    } else {
        Err(format!("{name}: expected a length within ±1e15 mm"))
    }
}

fn build(sensor: &str, t: f64, x: f64, y: f64, r: Option<&Raw>) -> Result<Sample, String> {
    let (t, x, y) = (finite("t_s", t)?, length("x_mm", x)?, length("y_mm", y)?);
    let z = r
        .and_then(|r| r.z_mm)
        .map(|z| length("z_mm", z))
        .transpose()?;
    match sensor {
        "uwb" => Ok(Sample::Uwb(UwbSample {
            t_s: t,
            p_world_mm: p2(x, y),
            z_mm: z,
            quality: opt_finite("quality", r.and_then(|r| r.quality))?,
        })),
        "vo" => {
            let confidence = opt_finite("confidence", r.and_then(|r| r.confidence))?;
            if confidence.is_some_and(|c| !(0.0..=3.0).contains(&c)) {
                return Err("confidence: expected a value in 0..3".into());
            }
            Ok(Sample::Vo(VoSample {
                t_s: t,
                p_vo_mm: p2(x, y),
                z_mm: z,
                yaw_rad: opt_finite("yaw_rad", r.and_then(|r| r.yaw_rad))?,
                platform_yaw_rad: opt_finite(
                    "platform_yaw_rad",
                    r.and_then(|r| r.platform_yaw_rad),
                )?,
                reset: r.and_then(|r| r.reset),
                confidence,
            }))
        }
        other => Err(format!(
            "sensor: expected \"uwb\" or \"vo\", found {}",
            quote(other)
        )),
    }
}

/// Parses one record line: a JSON object `{"sensor":"uwb"|"vo","t_s":..,"x_mm":..,
/// "y_mm":..}` with optional `reset`, `confidence`, `z_mm`, `yaw_rad`,
/// `platform_yaw_rad`, `quality`, or CSV `sensor,t_s,x_mm,y_mm[,reset]`. Any byte string
/// gives a value or an error message, never a panic.
pub fn parse_line(bytes: &[u8]) -> Result<Line, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "expected UTF-8 text".to_string())?;
    let line = text.trim();
    if line.is_empty() || line.starts_with('#') {
        return Ok(Line::Skip);
    }
    if line.starts_with('{') {
        let r: Raw = serde_json::from_str(line).map_err(|e| {
            let lead = text.len() - text.trim_start().len();
            format!(
                "invalid JSON record at column {}: {}",
                lead + e.column().max(1),
                crate::error::json_error_text(&e)
            )
        })?;
        return build(&r.sensor, r.t_s, r.x_mm, r.y_mm, Some(&r)).map(Line::Record);
    }
    let f: Vec<&str> = line.split(',').map(str::trim).collect();
    if f.first() == Some(&"sensor") {
        return Ok(Line::Skip);
    }
    if !(4..=5).contains(&f.len()) {
        return Err(format!(
            "expected sensor,t_s,x_mm,y_mm[,reset], found {} fields",
            f.len()
        ));
    }
    let num = |i: usize, name: &str| -> Result<f64, String> {
        f[i].parse::<f64>()
            .map_err(|_| format!("{name}: expected a number, found {}", quote(f[i])))
    };
    let (t, x, y) = (num(1, "t_s")?, num(2, "x_mm")?, num(3, "y_mm")?);
    let mut s = build(f[0], t, x, y, None)?;
    if let (Some(r), Sample::Vo(v)) = (f.get(4), &mut s) {
        v.reset = Some(
            r.parse::<i64>()
                .map_err(|_| format!("reset: expected an integer, found {}", quote(r)))?,
        );
    }
    Ok(Line::Record(s))
}

/// Appends a sample as one NDJSON record of [`parse_line`] (no newline), every field it
/// has, each number in the shortest form that reads back to the same bits (a simulated or
/// replayed log sent to `scfuse stream`). The sample's numbers must be finite.
pub fn sample_json(buf: &mut String, s: &Sample) {
    use std::fmt::Write;
    fn num(buf: &mut String, name: &str, v: Option<f64>) {
        if let Some(v) = v {
            let _ = write!(buf, ",\"{name}\":{v}");
        }
    }
    let (sensor, t, p) = match s {
        Sample::Uwb(u) => ("uwb", u.t_s, u.p_world_mm),
        Sample::Vo(v) => ("vo", v.t_s, v.p_vo_mm),
    };
    let _ = write!(buf, "{{\"sensor\":\"{sensor}\",\"t_s\":{t}");
    num(buf, "x_mm", Some(p.x));
    num(buf, "y_mm", Some(p.y));
    match s {
        Sample::Uwb(u) => {
            num(buf, "z_mm", u.z_mm);
            num(buf, "quality", u.quality);
        }
        Sample::Vo(v) => {
            num(buf, "z_mm", v.z_mm);
            num(buf, "yaw_rad", v.yaw_rad);
            num(buf, "platform_yaw_rad", v.platform_yaw_rad);
            num(buf, "confidence", v.confidence);
            if let Some(r) = v.reset {
                let _ = write!(buf, ",\"reset\":{r}");
            }
        }
    }
    buf.push('}');
}

/// Appends an estimate as one NDJSON object (no newline).
pub fn estimate_json(buf: &mut String, e: &Estimate) {
    buf.push_str("{\"t_s\":");
    push_fixed(buf, e.t_s, 6);
    buf.push_str(",\"x_mm\":");
    push_fixed(buf, e.p_world_mm.x, 3);
    buf.push_str(",\"y_mm\":");
    push_fixed(buf, e.p_world_mm.y, 3);
    buf.push_str(",\"source\":\"");
    buf.push_str(e.source.name());
    buf.push('"');
    if let Some(m) = e.mutual_err_mm {
        buf.push_str(",\"mutual_err_mm\":");
        push_fixed(buf, m, 3);
    }
    buf.push('}');
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_sample_written_as_a_record_reads_back_bit_for_bit() {
        let vo = VoSample {
            z_mm: Some(1000.25),
            yaw_rad: Some(-0.1),
            platform_yaw_rad: Some(3.0e-9),
            reset: Some(2),
            confidence: Some(3.0),
            ..VoSample::at(0.160_284_346_085_826_53, p2(1e-7, -2_500.123_456_789))
        };
        let uwb = UwbSample {
            z_mm: None,
            quality: Some(75.486),
            ..UwbSample::at(1734000000.123456, p2(986.6, -23.672))
        };
        for s in [
            Sample::Vo(vo),
            Sample::Uwb(uwb),
            Sample::Vo(VoSample::at(0.0, p2(0.0, 0.0))),
        ] {
            let mut line = String::from("kept ");
            sample_json(&mut line, &s);
            let record = line.strip_prefix("kept ").expect("appended");
            match parse_line(record.as_bytes()) {
                Ok(Line::Record(r)) => assert_eq!(r, s, "{record}"),
                other => panic!("{record}: {other:?}"),
            }
        }
    }

    #[test]
    fn json_and_csv_records() {
        let r = parse_line(
            br#"{"sensor":"vo","t_s":1.5,"x_mm":10,"y_mm":-2,"reset":3,"confidence":2,"extra":1}"#,
        );
        match r {
            Ok(Line::Record(Sample::Vo(v))) => {
                assert_eq!(v.t_s, 1.5);
                assert_eq!(v.reset, Some(3));
                assert_eq!(v.confidence, Some(2.0));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            parse_line(b"uwb,0.5,1000,2"),
            Ok(Line::Record(Sample::Uwb(_)))
        ));
        assert!(matches!(
            parse_line(b"vo,0.5,1,2,7"),
            Ok(Line::Record(Sample::Vo(VoSample { reset: Some(7), .. })))
        ));
        assert_eq!(parse_line(b"sensor,t_s,x_mm,y_mm"), Ok(Line::Skip));
        assert_eq!(parse_line(b"  # note"), Ok(Line::Skip));
        assert_eq!(parse_line(b""), Ok(Line::Skip));
    }

    #[test]
    fn malformed_records_are_errors() {
        for bad in [
            &b"gps,0,0,0"[..],
            b"uwb,0,0",
            b"uwb,x,0,0",
            b"uwb,0,nan,0",
            b"uwb,0,inf,0",
            br#"{"sensor":"uwb","t_s":0,"x_mm":0}"#,
            br#"{"sensor":"uwb","t_s":"0","x_mm":0,"y_mm":0}"#,
            br#"{"sensor":"vo","t_s":0,"x_mm":0,"y_mm":0,"confidence":9}"#,
            br#"{"sensor":"uwb","t_s":1e999,"x_mm":0,"y_mm":0}"#,
            // A length no sensor gives (a logger's 3.4e38 for a failed fix).
            b"uwb,0,3.4028235e38,0",
            br#"{"sensor":"vo","t_s":0,"x_mm":0,"y_mm":-1e300}"#,
            br#"{"sensor":"uwb","t_s":0,"x_mm":0,"y_mm":0,"z_mm":1e16}"#,
            b"\xff\xfe",
            b"{",
        ] {
            assert!(
                parse_line(bad).is_err(),
                "{:?}",
                String::from_utf8_lossy(bad)
            );
        }
        assert_eq!(
            parse_line(b"uwb,0,3.4028235e38,0"),
            Err("x_mm: expected a length within ±1e15 mm".to_string())
        );
        assert!(parse_line(b"uwb,0,1e15,-1e15").is_ok(), "the bound itself");
        // A JSON fault is placed by its column in the input line, leading blanks counted
        // (serde's own position counts within the trimmed record, always its line 1).
        assert_eq!(
            parse_line(br#"  {"sensor":"uwb","t_s":0,,}"#),
            Err("invalid JSON record at column 27: key must be a string".to_string())
        );
        assert_eq!(
            parse_line(br#"{"sensor":"vo","t_s":0,"x_mm":"a","y_mm":0,"reset":1.5}"#),
            Err(
                r#"invalid JSON record at column 33: invalid type: string "a", expected a number"#
                    .to_string()
            )
        );
        assert_eq!(
            parse_line(br#"{"sensor":"vo","t_s":0,"x_mm":1,"y_mm":0,"reset":1.5}"#),
            Err("invalid JSON record at column 52: invalid type: floating point `1.5`, expected an integer".to_string())
        );
    }

    proptest! {
        #[test]
        fn any_bytes_give_a_value_or_an_error(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse_line(&bytes);
        }
    }
}
