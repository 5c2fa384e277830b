//! The README's figures of the scripts under `bench/` that score scfuse rather than time
//! it: `facilities.py` (the 48 random facilities of "A UWB noisier than β" and of "The
//! static test's threshold flips the β ranking"), `delay_scatter.py` ("A UWB delay left
//! in the logs") and `live_recheck.py` ("On the drone"), held to what they print when they
//! run the binary under test.

use crate::docs::{logged, readme_says, table_rows};
use crate::readme_text::architecture_says;

/// `python3 bench/SCRIPT ARGS` with the binary under test, from the repository's root (the
/// scripts name configurations by their paths there); its standard output.
fn bench_script(script: &str, args: &[&str]) -> String {
    let o = std::process::Command::new("python3")
        .arg(format!("bench/{script}"))
        .args(["--bin", env!("CARGO_BIN_EXE_scfuse")])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap_or_else(|e| panic!("run python3 bench/{script}: {e}"));
    assert!(
        o.status.success(),
        "bench/{script} {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("UTF-8")
}

/// The rows of a script's table (`printed` after its header line), split at blanks.
fn columns(printed: &str) -> Vec<Vec<&str>> {
    (printed.lines().skip(1))
        .map(|l| l.split_whitespace().collect())
        .collect()
}

fn facilities(args: &[&str]) -> String {
    bench_script("facilities.py", args)
}

/// "A UWB delay left in the logs": the table of `bench/delay_scatter.py` (24 simulated
/// worst-case flights per scenario; the delay estimates' RMS error, their mean standard
/// error, the largest error in standard errors over the lags, and the `fuse` runs that
/// warn at each lag). Its last column is the script run on an older build, commit
/// `41e4739`, which the README names.
#[test]
fn the_readme_gives_what_bench_delay_scatter_prints() {
    let printed = bench_script("delay_scatter.py", &[]);
    // scenario, lag, flights, RMS error, mean standard error, max |z|, warned.
    let rows = columns(&printed);
    assert!(rows.iter().all(|r| r.len() == 7), "{printed}");
    let mut scenarios: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    scenarios.dedup();
    assert_eq!(scenarios.len(), 4, "{printed}");
    let readme = crate::docs::read("README.md");
    let table = crate::docs::table_under(
        &readme,
        "| scenario | RMS error | mean standard error | largest error in them |",
    );
    assert_eq!(table.len(), scenarios.len());
    for (name, line) in scenarios.iter().zip(table) {
        let lags: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == *name).collect();
        assert_eq!(lags.len(), 4, "the lags 0, 0.05, 0.1 and 0.2 s");
        assert!(
            lags.iter().all(|r| r[2..5] == lags[0][2..5]),
            "one scatter per scenario, whatever the lag: {lags:?}"
        );
        let largest = lags
            .iter()
            .map(|r| r[5])
            .max_by(|a, b| {
                a.parse::<f64>()
                    .expect("|z|")
                    .total_cmp(&b.parse().expect("|z|"))
            })
            .expect("four lags");
        let warned: Vec<&str> = lags.iter().map(|r| r[6]).collect();
        let label = match *name {
            "default" => "default".to_string(),
            other => format!("`examples/stress/{other}.toml`"),
        };
        let of = if *name == "default" {
            format!(" of {}", lags[0][2])
        } else {
            String::new()
        };
        let want = format!(
            "| {label} | {} s | {} s | {largest} | {}{of} |",
            lags[0][3],
            lags[0][4],
            warned.join(" / ")
        );
        assert!(
            line.starts_with(&want),
            "README.md's row {line:?} should begin {want:?}"
        );
        logged(&want);
    }
}

/// One configuration's figures over one set of flights, as the script's first table gives
/// them: the mean stop error, the worst flight's, the mean path RMSE (mm, as printed) and
/// how many flights `fuse` said β is below the UWB's noise.
struct SetRow {
    stop: String,
    worst: String,
    path: String,
    said: usize,
}

impl SetRow {
    /// The row's cells: configuration, set, stop error, worst flight, path RMSE, count.
    fn new(cells: &[&str]) -> Self {
        SetRow {
            stop: cells[2].to_string(),
            worst: cells[3].to_string(),
            path: cells[4].to_string(),
            said: cells[5].parse().expect("a count"),
        }
    }
}

/// The script's first table: per configuration, its rows for the `good` set (the VO right)
/// and the `bad` set (the VO lost), in that order.
fn summary(printed: &str) -> Vec<(String, SetRow, SetRow)> {
    let tables = table_rows(printed);
    let rows: Vec<Vec<&str>> = tables[0]
        .iter()
        .map(|r| r.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    rows.chunks(2)
        .map(|pair| {
            assert!(
                pair.len() == 2
                    && pair[0][1].starts_with("good")
                    && pair[1][1].starts_with("bad")
                    && pair[0][0] == pair[1][0],
                "rows of one configuration, good then bad: {pair:?}"
            );
            (
                pair[0][0].to_string(),
                SetRow::new(&pair[0]),
                SetRow::new(&pair[1]),
            )
        })
        .collect()
}

/// "A UWB noisier than β": its table of seven configurations over the two sets, the count
/// of flights whose `fuse` said β is below the noise, and, from `--per-flight`, the flights
/// it names where the anchor loses to the VO alone and the range of the anchored stops where
/// the VO fails. "The static test's threshold": what k_sig = 4 does on the same flights.
#[test]
fn the_readme_gives_what_bench_facilities_prints() {
    let configs = [
        ("spec", "self-corrective, SPEC"),
        ("beta=60", "β = 60 mm"),
        ("method=vo", "the VO alone"),
        ("method=ctra-uwb", "filtered UWB (`ctra-uwb`)"),
        ("examples/beta-noise.toml", "`beta_noise_k = 3`"),
        ("examples/hover-anchor.toml", "hover anchor"),
        ("examples/beta-noise-anchored.toml", "both"),
    ];
    let args: Vec<&str> = configs.iter().map(|c| c.0).collect();
    // The README's command, its configurations in its order.
    readme_says(&[format!("python3 bench/facilities.py {}", args.join(" "))]);
    let printed = facilities(&args);
    let rows = summary(&printed);
    assert_eq!(rows.len(), configs.len(), "{printed}");
    let readme_rows: Vec<String> = rows
        .iter()
        .zip(configs)
        .map(|((cfg, g, b), (arg, label))| {
            assert_eq!(cfg, arg);
            format!(
                "| {label} | {} | {} | {} | {} |",
                g.stop, g.worst, b.stop, b.worst
            )
        })
        .collect();
    let readme = crate::docs::read("README.md");
    let lines: Vec<&str> = readme.lines().collect();
    assert!(
        lines.windows(readme_rows.len()).any(|w| w == readme_rows),
        "README.md's table of the facilities should be:\n{}",
        readme_rows.join("\n")
    );
    readme_rows.iter().for_each(|r| logged(r));
    // ARCHITECTURE.md's item 14 reads the same rows.
    let good = |k: usize| &rows[k].1.stop;
    let bad = |k: usize| &rows[k].2.stop;
    architecture_says(&[format!(
        "SPEC's self-corrective is the filtered UWB ({} mm at the stops against `ctra-uwb`'s \
         {}, the VO alone {}, where the VO is right), and β raised to 3 σ of the measured \
         noise takes it to {} mm there, with no loss where the VO is lost ({} → {} mm), and to \
         {} and {} mm with the hover anchor",
        good(0),
        good(3),
        good(2),
        good(4),
        bad(0),
        bad(4),
        good(6),
        bad(6)
    )]);
    let (_, spec_good, spec_bad) = &rows[0];
    let said = spec_good.said + spec_bad.said;
    readme_says(&[format!(
        "in {said} of the 48 facilities above (the script's last column, which counts them: \
         {} and {})",
        spec_good.said, spec_bad.said
    )]);

    // The flights where the anchor loses most to the VO alone, and the anchored stops where
    // the VO fails.
    let printed = facilities(&[
        "--per-flight",
        "method=vo",
        "examples/hover-anchor.toml",
        "examples/beta-noise-anchored.toml",
    ]);
    let tables = table_rows(&printed);
    let flights: Vec<Vec<&str>> = tables[1]
        .iter()
        .map(|r| r.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(flights.len(), 48, "{printed}");
    let flight = |seed: &str| {
        flights
            .iter()
            .find(|f| f[1] == seed)
            .unwrap_or_else(|| panic!("no flight {seed} in:\n{printed}"))
    };
    let (f7, f20) = (flight("7"), flight("20"));
    assert_eq!(
        f7[4], f7[5],
        "seed 7 errs the same with or without beta_noise_k"
    );
    assert!(
        f7[2].contains("UWB 27 Hz σ 40 mm") && f7[2].contains("hovers 3.0 s"),
        "seed 7 is the README's facility: {}",
        f7[2]
    );
    readme_says(&[format!(
        "seed 7 (27 Hz, σ 40 mm, 3 s hovers) errs by {} mm hover-anchored, with or without \
         `beta_noise_k`, against {} mm for the VO alone; seed 20 by {} against {} mm",
        f7[4], f7[3], f20[4], f20[3]
    )]);
    let anchored_bad: Vec<f64> = flights
        .iter()
        .filter(|f| f[0] == "bad")
        .map(|f| f[4].parse().expect("a stop error"))
        .collect();
    readme_says(&[format!(
        "the same anchor holds the stops at {} mm (seeds 100 to 123)",
        crate::readme_text::range(&anchored_bad, 0)
    )]);

    // k_sig = 4 against SPEC's 3 on the same flights.
    let [(sg, sb), (kg, kb)] = against_spec("examples/k-sig-4.toml");
    readme_says(&[format!(
        "{} → {} mm at the stops where the VO is right (worst flight {} → {}) and {} → \
             {} mm where it fails, the path {} → {} and {} → {} mm",
        sg.stop, kg.stop, sg.worst, kg.worst, sb.stop, kb.stop, sg.path, kg.path, sb.path, kb.path
    )]);
}

/// `facilities.py` run with SPEC's configuration and with `config`, the README's command
/// for it held: each configuration's rows of the two sets, good then bad.
fn against_spec(config: &str) -> [(SetRow, SetRow); 2] {
    readme_says(&[format!("`python3 bench/facilities.py spec {config}`")]);
    let mut rows = summary(&facilities(&["spec", config])).into_iter();
    let mut next = || {
        let (_, good, bad) = rows.next().expect("a configuration's rows");
        (good, bad)
    };
    [next(), next()]
}

/// "A facility's own axes": no initial course against SPEC's ψ = 0 on the same random
/// facilities, whose plans point every way.
#[test]
fn the_readme_gives_what_bench_facilities_prints_with_no_initial_course() {
    let [(sg, sb), (ng, nb)] = against_spec("examples/no-initial-course.toml");
    readme_says(&[format!(
        "{} → {} mm at the stops where the VO is right and {} → {} mm where it fails",
        sg.stop, ng.stop, sb.stop, nb.stop
    )]);
}

/// "On the drone", false moves: `bench/live_recheck.py` streams 72 simulated worst-case
/// flights (four UWB scenarios, seeds 1 to 6, three lags) with a live `"auto"` delay,
/// whose lag is constant along each flight, so that every move a recheck makes is false.
/// Each stream's first estimate is within 0.1 s of its lag, and none moves. (The README's
/// hour-long `--repeat 5` run takes five times as long and is not run here.)
#[test]
fn the_readme_gives_what_bench_live_recheck_prints() {
    let printed = bench_script("live_recheck.py", &[]);
    // scenario, lag, streams, estimates, max error of the first estimate, moved; then the
    // total.
    let all = columns(&printed);
    let (total, rows) = all.split_last().expect("a total line");
    assert_eq!(rows.len(), 12, "four scenarios, three lags each: {printed}");
    let num = |s: &str| {
        s.parse::<f64>()
            .unwrap_or_else(|_| panic!("{s}: {printed}"))
    };
    let mut streams = 0.0;
    for r in rows {
        assert_eq!(r.len(), 6, "{printed}");
        assert_eq!(r[2], "6", "seeds 1 to 6: {printed}");
        assert!(num(r[3]) >= num(r[2]), "every stream estimates: {printed}");
        assert!(num(r[4]) < 0.1, "first estimates near the lag: {printed}");
        assert_eq!(r[5], "0", "a false move: {printed}");
        streams += num(r[2]);
    }
    let last = format!("{streams} streams, 0 moved their delay");
    assert_eq!(total.join(" "), last, "{printed}");
    // Each scenario's three lags, the same for all, as the README writes them (0.10 reads
    // 0.1).
    let lags: Vec<Vec<String>> = (rows.chunks(3))
        .map(|c| c.iter().map(|r| num(r[1]).to_string()).collect())
        .collect();
    assert!(lags.iter().all(|l| *l == lags[0]), "{printed}");
    let lags = format!("{} and {}", lags[0][..2].join(", "), lags[0][2]);
    // The laboratory's flight, then the stress scenarios laid over it.
    let names: Vec<&str> = rows.chunks(3).map(|c| c[0][0]).collect();
    let [lab, first, middle @ .., last] = &names[..] else {
        panic!("the laboratory and two stress scenarios or more: {printed}")
    };
    let middle: String = middle.iter().map(|n| format!(", `{n}.toml`")).collect();
    readme_says(&[
        format!(
            "`examples/{lab}.toml` alone and with the UWB of `examples/stress/{first}.toml`\
             {middle} and `{last}.toml`"
        ),
        format!("seeds 1 to {}, their UWB stamps {lags} s late", rows[0][2]),
        format!("None of its {streams} streams moved its delay"),
    ]);
}
