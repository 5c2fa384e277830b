//! Diagnostic: error of a method's output against truth as a function of time since the
//! hover began, averaged over the stops of several flights.
use scfuse_core::metrics::truth_at;
use scfuse_core::{run::replay, Config, Method};
use scfuse_sim::{simulate, Case, Scenario};

fn main() {
    let m = std::env::args()
        .nth(1)
        .and_then(|s| Method::from_name(&s))
        .unwrap_or(Method::CtraUwb);
    let sc = Scenario::default();
    let cfg = Config::default();
    let mut bins = vec![(0.0f64, 0usize); 80];
    for seed in 0..5 {
        let logs = simulate(&sc, Case::Best, seed);
        let out = replay(m, &cfg, &logs.plan_points(), &logs.uwb, &logs.vo);
        // hover starts
        let mut starts = vec![];
        for w in logs.truth.windows(2) {
            if w[0].stop.is_none() && w[1].stop.is_some() {
                starts.push(w[1].t_s);
            }
        }
        for e in &out.estimates {
            for &t0 in &starts {
                let d = e.t_s - t0 + 2.0;
                if (0.0..8.0).contains(&d) {
                    let tr = truth_at(&logs.truth, e.t_s).unwrap();
                    let b = (d * 10.0) as usize;
                    bins[b].0 += (e.p_world_mm - tr).norm();
                    bins[b].1 += 1;
                }
            }
        }
    }
    for (i, (s, n)) in bins.iter().enumerate() {
        if i % 2 == 0 {
            println!(
                "t-t_hover {:5.1}s  err {:6.1} mm",
                i as f64 / 10.0 - 2.0,
                s / (*n).max(1) as f64
            );
        }
    }
}
