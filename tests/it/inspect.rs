//! `scfuse inspect` on a simulated flight, and on copies of it with what real rigs get
//! wrong: a UWB delay, a sparse UWB, a plan in another unit, a time going back, a VO frame
//! turned, a VO in metres, a malformed line.

use crate::util::{inspect_args, line_starting, noise_axes, ok, scfuse, stderr, Scratch};

/// `scfuse inspect` on the UWB log `uwb` of `d`, its simulated VO and the plan `plan`.
fn inspect(d: &Scratch, uwb: &str, plan: &str) -> String {
    let (u, v, p) = (d.s(uwb), d.s("f/vo.csv"), d.s(plan));
    inspect_args(&["--uwb", &u, "--vo", &v, "--plan", &p])
}

/// Simulates the flight both tests inspect into `f` of `d` (best case, seed 4).
fn simulated(d: &Scratch) {
    ok(scfuse(&[
        "simulate",
        "--case",
        "best",
        "--seed",
        "4",
        "--out",
        &d.s("f"),
    ]));
}

/// The number after `key` in `text` (the first occurrence).
fn number_after(text: &str, key: &str) -> f64 {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("no {key:?} in {text}"))
        + key.len();
    let s: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    s.parse()
        .unwrap_or_else(|_| panic!("{key:?} then {s:?} in {text}"))
}

/// Writes `to` in `d`: the CSV file `from` of `d` with `edit` applied to each data row's
/// fields (row index from 0), the row kept when it returns true. Its path.
fn edited(
    d: &Scratch,
    from: &str,
    to: &str,
    mut edit: impl FnMut(usize, &mut Vec<String>) -> bool,
) -> String {
    let text = d.read(from);
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().expect("header"));
    for (k, l) in lines.enumerate() {
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        if edit(k, &mut f) {
            out.push_str(&f.join(","));
            out.push('\n');
        }
    }
    d.write(to, &out)
}

/// `fields` of a row, read as numbers, replaced by `f` of them, written with `dp`
/// decimals.
fn map_fields(fields: &mut [String], dp: usize, f: impl Fn(&[f64]) -> Vec<f64>) {
    let v: Vec<f64> = fields.iter().map(|x| x.parse().expect("number")).collect();
    for (x, y) in fields.iter_mut().zip(f(&v)) {
        *x = format!("{y:.dp$}");
    }
}

#[test]
fn inspect_reads_rates_noise_delay_and_plan_fit_and_warns_about_what_fuse_would_miss() {
    let d = Scratch::new("inspect");
    simulated(&d);
    let stops = d.read("f/plan.csv").lines().count() - 1;
    // As simulated: SPEC's rates, no delay, nothing to warn about.
    let clean = inspect(&d, "f/uwb.csv", "f/plan.csv");
    assert!(!clean.contains("warning:"), "{clean}");
    let rate = |line: &str| {
        let end = line
            .find(" Hz (median")
            .unwrap_or_else(|| panic!("no rate in {line}"));
        let start = line[..end].rfind(' ').expect("space") + 1;
        line[start..end].parse::<f64>().expect("rate")
    };
    let line = |text: &str, head: &str| line_starting(text, head).to_string();
    assert!((rate(&line(&clean, "uwb ")) - 27.0).abs() < 1.0, "{clean}");
    assert!((rate(&line(&clean, "vo ")) - 200.0).abs() < 1.0, "{clean}");
    let sigma = number_after(&clean, "σ ≈ ");
    assert!((30.0..120.0).contains(&sigma), "{clean}");
    // Against SPEC's R of 25 mm² (5 mm): the covariance `stream --mavlink` sends is said.
    assert!(
        line(&clean, "uwb noise: ").contains(
            "the filter's R takes 5.0 mm (ekf.r), so its P claims less than the filtered UWB errs by"
        ),
        "{clean}"
    );
    assert!(
        number_after(&clean, "the UWB looks ").abs() < 0.05,
        "{clean}"
    );
    assert!(
        clean.contains(&format!(
            "{stops} stops; the UWB track comes within γ = 100 mm of {stops}"
        )),
        "{clean}"
    );
    assert!(
        clean.contains(&format!("; {stops} in the plan's order")),
        "{clean}"
    );
    // The VO's own noise, the clean sensor's: about the simulated 1 mm, far below the UWB's.
    let vo_sigma = number_after(&line(&clean, "vo noise: "), "σ ≈ ");
    assert!((0.3..3.0).contains(&vo_sigma), "{clean}");
    // With an R that fits the UWB's scatter, nothing is said of it.
    let fits = d.write(
        "r-fits.toml",
        "[ekf]\nr = [5000.0, 5000.0, 0.01, 0.01, 0.01, 0.09]\n",
    );
    let fitted = inspect_args(&["--uwb", &d.s("f/uwb.csv"), "--config", &fits]);
    assert!(!line(&fitted, "uwb noise: ").contains("ekf.r"), "{fitted}");
    // The two logs given for each other: the noisy one is then the VO, and said.
    let (u, v, p) = (d.s("f/uwb.csv"), d.s("f/vo.csv"), d.s("f/plan.csv"));
    let swapped = inspect_args(&["--uwb", &v, "--vo", &u, "--plan", &p]);
    let w = line(
        &swapped,
        "warning: the VO's positions are noisier than the UWB's",
    );
    assert!(
        (number_after(&w, "σ ≈ ") - sigma).abs() < 0.1 * sigma
            && w.ends_with("given for each other?"),
        "{w}"
    );
    // `fuse` says it too, as soon as it has its first samples of both.
    let e = stderr(&scfuse(&[
        "fuse",
        "--plan",
        &p,
        "--uwb",
        &v,
        "--vo",
        &u,
        "--out",
        &d.s("swapped.csv"),
    ]));
    assert!(
        e.contains("warning: at ") && e.contains("the VO's positions are noisier than the UWB's"),
        "{e}"
    );
    // A VO that reads 0.8 of every length: the plan's hops, flown, say it is the VO.
    let short = edited(&d, "f/vo.csv", "short.csv", |_, f| {
        map_fields(&mut f[1..3], 3, |p| vec![p[0] * 0.8, p[1] * 0.8]);
        true
    });
    let (u, p) = (d.s("f/uwb.csv"), d.s("f/plan.csv"));
    let text = inspect_args(&["--uwb", &u, "--vo", &short, "--plan", &p]);
    let plan_line = line(&text, "vo scale against the plan: ");
    let plan_scale = number_after(&plan_line, "the VO covered ");
    assert!((plan_scale - 0.8).abs() < 0.03, "{text}");
    assert!(
        text.contains("against the plan's hops the VO covers 0.8")
            && text.contains("so the VO misreads distances"),
        "{text}"
    );
    assert!(
        clean.contains("vo scale against the plan: over "),
        "{clean}"
    );
    // The plan listed backwards: every stop reached, few in its order, and said.
    let mut rows: Vec<String> = d.read("f/plan.csv").lines().map(str::to_string).collect();
    rows[1..].reverse();
    d.write("reversed.csv", &(rows.join("\n") + "\n"));
    let reversed = inspect(&d, "f/uwb.csv", "reversed.csv");
    let warning = reversed
        .lines()
        .find(|l| {
            l.starts_with(&format!(
                "warning: the UWB track reaches {stops} stops, but only"
            ))
        })
        .unwrap_or_else(|| panic!("no order warning: {reversed}"));
    assert!(
        warning.contains("list its stops in that order"),
        "{warning}"
    );
    let scale = number_after(&clean, "the VO covered ");
    assert!((scale - 1.0).abs() < 0.05, "{clean}");
    // The same findings as JSON, numbers as found.
    let (u, v, p) = (d.s("f/uwb.csv"), d.s("f/vo.csv"), d.s("f/plan.csv"));
    let j: serde_json::Value = serde_json::from_str(&inspect_args(&[
        "--uwb", &u, "--vo", &v, "--plan", &p, "--json",
    ]))
    .expect("JSON");
    assert!(
        (j["uwb"]["rate_hz"].as_f64().expect("rate") - 27.0).abs() < 1.0,
        "{j}"
    );
    assert!(
        (j["uwb_sigma_mm"].as_f64().expect("σ") - sigma).abs() < 0.05,
        "{j}"
    );
    assert_eq!(
        j["stop_closest_uwb_mm"].as_array().map(Vec::len),
        Some(stops),
        "{j}"
    );
    assert_eq!(j["warnings"].as_array().map(Vec::len), Some(0), "{j}");
    // The UWB stamped 0.3 s late: the delay, and the setting that removes it.
    edited(&d, "f/uwb.csv", "late.csv", |_, f| {
        map_fields(&mut f[..1], 6, |t| vec![t[0] + 0.3]);
        true
    });
    let late = inspect(&d, "late.csv", "f/plan.csv");
    let lag = number_after(&late, "the UWB looks ");
    assert!((lag - 0.3).abs() < 0.05, "{late}");
    assert!(late.contains("s behind the VO"), "{late}");
    assert!(late.contains("0.30 s of that delay is left"), "{late}");
    assert!(late.contains("set time.uwb_delay_s = 0.30"), "{late}");
    // Configured, the delay is left out of the warning.
    let set = d.write("late.toml", "[time]\nuwb_delay_s = 0.3\n");
    let (late_uwb, vo) = (d.s("late.csv"), d.s("f/vo.csv"));
    let configured = inspect_args(&["--uwb", &late_uwb, "--vo", &vo, "--config", &set]);
    assert!(configured.contains("s behind the VO"), "{configured}");
    assert!(!configured.contains("warning:"), "{configured}");
    // What pairs the logs by time is judged with the configured delay subtracted, as
    // `fuse` fuses them: the frame residual and the VO's lengths of the logs on time.
    let residual = |text: &str| -> f64 {
        let head = text.split(" mm RMS residual").next().unwrap_or_default();
        head.rsplit(' ')
            .next()
            .and_then(|n| n.parse().ok())
            .expect(text)
    };
    let (on_time, lagged) = (residual(&clean), residual(&late));
    assert_eq!(residual(&configured), on_time, "{configured}");
    assert!(lagged > on_time + 3.0, "{late}");
    let covered = |text: &str| number_after(text, "the VO covered ");
    assert_eq!(covered(&configured), covered(&clean), "{configured}");
    assert!(covered(&late) < covered(&clean) - 0.03, "{late}");
    // One fix in five: 5.4 Hz, below the rate of a §5 fit.
    edited(&d, "f/uwb.csv", "sparse.csv", |k, _| k % 5 == 0);
    let sparse = inspect(&d, "sparse.csv", "f/plan.csv");
    assert!(
        sparse.contains("warning: the UWB runs at 5.4 Hz, below 8 Hz"),
        "{sparse}"
    );
    // With so few courses measured, SPEC's ψ = 0 shapes the run; not without a course.
    let course = "SPEC's filter draws its course from the positions, from ψ = 0 along x";
    assert!(sparse.contains(course), "{sparse}");
    let none = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/no-initial-course.toml"
    );
    let (u, v, p) = (d.s("sparse.csv"), d.s("f/vo.csv"), d.s("f/plan.csv"));
    let without = inspect_args(&["--uwb", &u, "--vo", &v, "--plan", &p, "--config", none]);
    assert!(
        without.contains("below 8 Hz") && !without.contains(course),
        "{without}"
    );
    // One fix in three: 9 Hz, where a filled window holds 5 fixes, a fit of few.
    edited(&d, "f/uwb.csv", "thin.csv", |k, _| k % 3 == 0);
    let thin = inspect(&d, "thin.csv", "f/plan.csv");
    assert!(
        thin.contains("warning: the UWB runs at 9.0 Hz: a §5 window of 0.5 s holds 5 fixes"),
        "{thin}"
    );
    assert!(
        !sparse.contains("fixes (14 at the nominal 27 Hz of ekf.t0_s)"),
        "{sparse}"
    );
    assert!(
        !clean.contains("fixes (14 at the nominal 27 Hz of ekf.t0_s)"),
        "{clean}"
    );
    // A plan in metres read as millimetres: no stop is reached.
    edited(&d, "f/plan.csv", "plan-m.csv", |_, f| {
        map_fields(&mut f[..2], 6, |p| vec![p[0] / 1000.0, p[1] / 1000.0]);
        true
    });
    let wrong = inspect(&d, "f/uwb.csv", "plan-m.csv");
    assert!(
        wrong.contains("the UWB track never comes within γ = 100 mm of"),
        "{wrong}"
    );
    // Its stops are a few millimetres apart, closer than 2γ: the detector would end each
    // instance as it starts, and `fuse` says so too.
    assert!(
        wrong.contains("warning: the plan's stops ") && wrong.contains("less than 2γ = 200 mm"),
        "{wrong}"
    );
    // A time going back is counted and named, not refused as `fuse` refuses it.
    edited(&d, "f/uwb.csv", "back.csv", |k, f| {
        if k == 300 {
            f[0] = "1.000000".into();
        }
        true
    });
    let back = inspect(&d, "back.csv", "f/plan.csv");
    assert!(back.contains("; 1 going back"), "{back}");
    assert!(
        back.contains("1 row has a time before the row above;"),
        "{back}"
    );
    // That was one row out of turn. The UWB's clock 10 s back from its 300th fix on, the
    // rows after it staying behind, is a clock that went back, and said to be one.
    edited(&d, "f/uwb.csv", "stepped.csv", |k, f| {
        if k >= 300 {
            map_fields(&mut f[..1], 6, |t| vec![t[0] - 10.0]);
        }
        true
    });
    let stepped = inspect(&d, "stepped.csv", "f/plan.csv");
    assert!(
        stepped.contains("1 row has a time before the row above (the longest step back, ")
            && stepped.contains("a clock that went back"),
        "{stepped}"
    );
    // `--json` says the same: the step for the clock, nothing for the row out of turn.
    let clock_back = |uwb: &str| {
        let (u, v) = (d.s(uwb), d.s("f/vo.csv"));
        let j: serde_json::Value =
            serde_json::from_str(&inspect_args(&["--uwb", &u, "--vo", &v, "--json"]))
                .expect("json");
        j["uwb"]["clock_went_back_s"].as_f64()
    };
    assert!(clock_back("stepped.csv").is_some_and(|s| (s - 10.0).abs() < 0.1));
    assert_eq!(clock_back("back.csv"), None);
    // The VO turned by 0.5 rad in its own frame: the rotation, named, and no warning when
    // `fuse` is to fit the frame.
    let (sn, cs) = 0.5f64.sin_cos();
    let turned = edited(&d, "f/vo.csv", "turned.csv", |_, f| {
        map_fields(&mut f[1..3], 3, |p| {
            vec![cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]]
        });
        true
    });
    // The VO in metres under an _mm header: its lengths are a thousandth of the UWB's.
    let vo_m = edited(&d, "f/vo.csv", "vo-m.csv", |_, f| {
        map_fields(&mut f[1..3], 6, |p| vec![p[0] / 1000.0, p[1] / 1000.0]);
        true
    });
    let uwb = d.s("f/uwb.csv");
    let metres = inspect_args(&["--uwb", &uwb, "--vo", &vo_m]);
    assert!(
        metres.contains(
            "warning: the VO's lengths are 0.00 of the UWB's: check the VO log's length unit"
        ),
        "{metres}"
    );
    // The spreads `fuse`'s length check compares: the VO's a thousandth of the UWB's.
    let spread = line(&metres, "spread about the mean (RMS): ");
    let (su, sv) = (number_after(&spread, "UWB "), number_after(&spread, "VO "));
    assert!((sv * 1000.0 / su - 1.0).abs() < 0.1, "{spread}");
    assert!(
        metres.contains("the VO's lengths look like metres"),
        "{metres}"
    );
    let fit = d.write("fit.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let run = |extra: &[&str]| {
        let mut args = vec!["--uwb", uwb.as_str(), "--vo", &turned];
        args.extend_from_slice(extra);
        inspect_args(&args)
    };
    let world = run(&[]);
    let theta = number_after(&world, "rotation ");
    assert!((theta + 28.6).abs() < 1.0, "{world}");
    assert!(
        world.contains("warning: that rotation moves the VO track"),
        "{world}"
    );
    let fitted = run(&["--config", &fit]);
    assert!(fitted.contains("vo_frame = \"estimate\""), "{fitted}");
    assert!(!fitted.contains("warning: that rotation"), "{fitted}");
    assert!(!world.contains("mirrored") && !fitted.contains("mirrored"));
    // The VO turned and with x and y swapped (NED against the UWB's ENU): a mirror, which
    // fitting the frame does not undo, so it is said either way, instead of the rotation.
    let swapped = edited(&d, "turned.csv", "swapped.csv", |_, f| {
        f.swap(1, 2);
        true
    });
    for extra in [&[][..], &["--config", &fit]] {
        let mut args = vec!["--uwb", uwb.as_str(), "--vo", &swapped];
        args.extend_from_slice(extra);
        let m = inspect_args(&args);
        let line = m
            .lines()
            .find(|l| l.starts_with("warning: the VO looks mirrored"))
            .unwrap_or_else(|| panic!("no mirror warning: {m}"));
        assert!(line.contains("swap its x and y"), "{line}");
        assert!(!m.contains("warning: that rotation"), "{m}");
    }
    // The UWB alone: its lines and the plan's, nothing of a VO.
    let (sparse_uwb, plan) = (d.s("sparse.csv"), d.s("f/plan.csv"));
    let alone = inspect_args(&["--uwb", &sparse_uwb, "--plan", &plan]);
    assert!(
        alone.starts_with("uwb ") && alone.contains("\nplan "),
        "{alone}"
    );
    assert!(
        !alone.contains("\nvo ") && !alone.contains("delay:"),
        "{alone}"
    );
    assert!(alone.contains("below 8 Hz"), "{alone}");
    // A malformed log is refused with its file, line and column, as everywhere.
    let bad = d.write("bad.csv", "t_s,x_mm,y_mm\n0.0,1,2\n0.1,nan,2\n");
    let o = scfuse(&["inspect", "--uwb", &bad, "--vo", &d.s("f/vo.csv")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.csv:3:"), "{}", stderr(&o));
}

/// A UWB whose latency grows by 0.3 s a minute into the flight: the delay along the logs
/// (windows of at least twice `time.delay_check_s`, 20 s here) reads it in the second
/// window and not in the first, and a warning says that one delay for the whole log
/// leaves the difference; the flight as simulated has no such warning. `--json` gives
/// the windows and the two told apart.
#[test]
fn inspect_warns_when_the_uwb_delay_moves_along_the_logs() {
    let d = Scratch::new("inspect-along");
    simulated(&d);
    let config = d.write("c.toml", "[time]\ndelay_check_s = 20\n");
    let step = edited(&d, "f/uwb.csv", "step.csv", |_, f| {
        map_fields(&mut f[..1], 6, |t| {
            vec![if t[0] >= 60.0 { t[0] + 0.3 } else { t[0] }]
        });
        true
    });
    let (v, p) = (d.s("f/vo.csv"), d.s("f/plan.csv"));
    let run = |u: &str, json: bool| {
        let mut args = vec!["--uwb", u, "--vo", &v, "--plan", &p, "--config", &config];
        if json {
            args.push("--json");
        }
        inspect_args(&args)
    };
    let clean = run(&d.s("f/uwb.csv"), false);
    assert!(
        clean.contains("delay along the logs: over 2 windows of ")
            && !clean.contains("the UWB delay moves"),
        "{clean}"
    );
    let moved = run(&step, false);
    let warning = moved
        .lines()
        .find(|l| l.starts_with("warning: the UWB delay moves along the logs: "))
        .unwrap_or_else(|| panic!("no warning: {moved}"));
    // The whole log's estimate is a blend of the two.
    let whole = number_after(&moved, "the UWB looks ");
    assert!((0.1..0.2).contains(&whole), "{moved}");
    let first = number_after(warning, "along the logs: ");
    let second = number_after(warning, " against ");
    assert!(
        first.abs() < 0.05 && (second - 0.3).abs() < 0.05,
        "{warning}"
    );
    let j: serde_json::Value = serde_json::from_str(&run(&step, true)).expect("json");
    assert_eq!(
        j["delay_along"].as_array().expect("windows").len(),
        2,
        "{j}"
    );
    assert_eq!(j["delay_moves"], serde_json::json!([0, 1]), "{j}");
}

/// Beyond SPEC: a plan 150 mm off the hovers, more than γ, which the UWB track still comes
/// within γ of on its way (the closest approach, made while flying, does not show it), is
/// named by where the drone hovered; the plan as flown is not, every stop with its hover.
#[test]
fn inspect_names_a_plan_the_drone_hovered_farther_than_gamma_from() {
    let d = Scratch::new("inspect-hovers");
    simulated(&d);
    let stops = d.read("f/plan.csv").lines().count() - 1;
    let clean = inspect(&d, "f/uwb.csv", "f/plan.csv");
    assert!(
        clean.contains(&format!("lies within γ of {stops} stops"))
            && number_after(&clean, "lies within γ of ") as usize == stops
            && !clean.contains("the drone hovered a median"),
        "{clean}"
    );
    let near = number_after(&clean, &format!("lies within γ of {stops} stops (median "));
    assert!(near < 30.0, "{clean}");
    edited(&d, "f/plan.csv", "off.csv", |_, f| {
        map_fields(&mut f[..2], 3, |v| vec![v[0] + 90.0, v[1] + 120.0]);
        true
    });
    let off = inspect(&d, "f/uwb.csv", "off.csv");
    let w = off
        .lines()
        .find(|l| l.starts_with("warning: the drone hovered a median of "))
        .unwrap_or_else(|| panic!("{off}"));
    let median = number_after(w, "a median of ");
    assert!((110.0..160.0).contains(&median), "{w}");
    assert!(w.contains("set detector.gamma_mm above"), "{w}");
    // What made it worth saying: fuse estimates most of those stops without the UWB (from
    // the hovering VO; the 12-minute flight misses most of its stops instead).
    let (u, v, p) = (d.s("f/uwb.csv"), d.s("f/vo.csv"), d.s("off.csv"));
    let stops_out = d.s("stops.csv");
    ok(scfuse(&[
        "fuse",
        "--plan",
        &p,
        "--uwb",
        &u,
        "--vo",
        &v,
        "--out",
        &d.s("fused.csv"),
        "--stops",
        &stops_out,
    ]));
    let from_uwb = d
        .read("stops.csv")
        .lines()
        .filter(|l| matches!(l.split(',').nth(5), Some("cluster" | "density")))
        .count();
    assert!(2 * from_uwb < stops, "{from_uwb} of {stops} from the UWB");
}

/// Beyond SPEC: `inspect` says a sensor's noise along x and along y apart only when they
/// differ (the simulated UWB is as noisy along both), and a VO held still along y (a
/// planar odometry on a rail, say) is said to be noisy along x only, not infinitely more.
/// The genuine Pozyx export, three times as noisy along x, is in `real_data`.
#[test]
fn inspect_says_the_noise_along_each_axis_apart_only_when_they_differ() {
    let d = Scratch::new("inspect-axes");
    simulated(&d);
    let rail = edited(&d, "f/vo.csv", "rail.csv", |_, f| {
        f[2] = "0.000".to_string();
        true
    });
    let out = inspect_args(&["--uwb", &d.s("f/uwb.csv"), "--vo", &rail]);
    let line = |sensor: &str| line_starting(&out, &format!("{sensor} noise: σ ≈ "));
    let (x, y) = noise_axes(line("uwb"));
    assert!((x / y - 1.0).abs() < 0.1, "{out}");
    assert!(!line("uwb").contains("times as noisy"), "{out}");
    assert!(line("vo").contains(", y 0.0 mm;"), "{out}");
    assert!(line("vo").ends_with(": noisy along x only"), "{out}");
    let words = || out.split(|c: char| !c.is_alphanumeric());
    assert!(!words().any(|w| w == "inf" || w == "NaN"), "{out}");
}
