//! Prints the raw-sensor rows against the paper's calibration targets (SPEC §11) and every
//! row of the experiment: `cargo run --release -p scfuse-sim --example calibrate [TRIALS]`.
use scfuse_sim::experiment::{rows, run, Experiment};

fn main() {
    let trials = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let config = match std::env::args().nth(2) {
        Some(p) => {
            scfuse_core::Config::from_toml(&p, &std::fs::read_to_string(&p).expect("config"))
                .expect("valid")
        }
        None => scfuse_core::Config::default(),
    };
    let e = Experiment {
        trials,
        config,
        ..Experiment::default()
    };
    let res = run(&e, true, &|| {});
    for r in rows(&res) {
        let s = &r.summary;
        let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:7.2}"));
        println!(
            "{:16} {:5} {:>4} {:11} stop {} sd {} bias {} det {} path {} truth {} restarts {:5.2} missed {:4.2} vo% {}",
            r.key.method.name(), r.key.case.name(), r.key.beta_mm.map_or("-".into(), |b| format!("{b}")), r.key.reading.name(),
            f(s.stop_err_mean_mm), f(s.stop_err_sd_mm), f(s.stop_bias_mm), f(s.detect_err_mean_mm), f(s.rmse_path_mm), f(s.rmse_truth_mm), s.restarts, s.stops_missed, f(s.vo_selected_pct)
        );
    }
}
