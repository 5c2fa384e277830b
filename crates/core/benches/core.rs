//! Criterion benchmarks of the core: one EKF step, one Algorithm 1 insertion stream,
//! the whole self-corrective pipeline per input sample on a seeded synthetic flight, and one
//! long hover with and without the hover anchor.
// Tests and benchmarks may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scfuse_core::config::{Config, DetectorConfig, EkfConfig, MotionModel};
use scfuse_core::derive::Deriver;
use scfuse_core::detector::{Detector, Obs};
use scfuse_core::ekf::{Ctra, Noise, State};
use scfuse_core::io::VoLog;
use scfuse_core::methods::Pipeline;
use scfuse_core::{p2, run, Method, Outputs, UwbSample, VoSample};

fn ekf_step(c: &mut Criterion) {
    let noise = Noise::from_config(&EkfConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let meas: Vec<(f64, f64)> = (0..4096)
        .map(|_| (rng.gen_range(-70.0..70.0), rng.gen_range(-70.0..70.0)))
        .collect();
    c.bench_function("ekf_predict_update", |b| {
        let mut f = Ctra::new(
            State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            0.0,
            MotionModel::Ctra,
            noise,
        );
        let mut d = Deriver::new(Config::default().derive);
        let mut k = 0usize;
        b.iter(|| {
            k += 1;
            let t = k as f64 / 27.0;
            let (x, y) = meas[k % meas.len()];
            let m = d.push(t, 400.0 * t + x, y);
            f.predict(t);
            let _ = black_box(f.update(&m.u, &m.mask));
        })
    });
}

fn detector_insert(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let pts: Vec<_> = (0..5000)
        .map(|_| p2(rng.gen_range(-15.0..15.0), rng.gen_range(-15.0..15.0)))
        .collect();
    let mut g = c.benchmark_group("algorithm1");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("insert_5000_dense", |b| {
        b.iter_batched(
            || {
                Detector::new(
                    DetectorConfig {
                        k1: 1_000_000,
                        k2: 1_000_000,
                        ..DetectorConfig::default()
                    },
                    vec![p2(0.0, 0.0), p2(5000.0, 0.0)],
                )
            },
            |mut d| {
                for (k, p) in pts.iter().enumerate() {
                    black_box(d.step(&Obs::Uwb {
                        t: k as f64 * 0.037,
                        y_u: *p,
                    }));
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

/// A 12-minute flight: 200 Hz VO and 27 Hz UWB around the lab loop, repeated.
fn flight(minutes: f64) -> (Vec<scfuse_core::P2>, Vec<UwbSample>, VoLog) {
    let plan: Vec<_> = [
        (1000.0, 0.0),
        (2000.0, 0.0),
        (3000.0, 1000.0),
        (3000.0, 2000.0),
        (2000.0, 3000.0),
        (1000.0, 3000.0),
        (0.0, 2000.0),
        (0.0, 1000.0),
    ]
    .iter()
    .map(|&(x, y)| p2(x, y))
    .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = (minutes * 60.0 * 200.0) as usize;
    let pos = |t: f64| {
        // 10 s per stop: 5 s hover, 5 s to the next one.
        let k = (t / 10.0) as usize;
        let f = ((t % 10.0) - 5.0).max(0.0) / 5.0;
        let (a, b) = (plan[k % plan.len()], plan[(k + 1) % plan.len()]);
        a + (b - a) * f
    };
    let vo = (0..n)
        .map(|i| {
            let t = i as f64 / 200.0;
            VoSample::at(t, pos(t))
        })
        .collect();
    let uwb = (0..(n as f64 * 27.0 / 200.0) as usize)
        .map(|i| {
            let t = i as f64 / 27.0;
            UwbSample::at(
                t,
                pos(t) + p2(rng.gen_range(-100.0..100.0), rng.gen_range(-100.0..100.0)),
            )
        })
        .collect();
    (
        plan,
        uwb,
        VoLog {
            samples: vo,
            has_reset: false,
        },
    )
}

/// Benchmarks `run::replay` of `self-corrective` on the logs as `name` in `g`.
fn bench_replay(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    cfg: &Config,
    plan: &[scfuse_core::P2],
    uwb: &[UwbSample],
    vo: &VoLog,
) {
    g.bench_function(name, |b| {
        b.iter(|| {
            black_box(
                run::replay(Method::SelfCorrective, cfg, plan, uwb, vo)
                    .estimates
                    .len(),
            )
        })
    });
}

fn pipeline(c: &mut Criterion) {
    let (plan, uwb, vo) = flight(12.0);
    let n = (uwb.len() + vo.samples.len()) as u64;
    let cfg = Config::default();
    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements(n));
    g.sample_size(10);
    bench_replay(&mut g, "self_corrective_12min", &cfg, &plan, &uwb, &vo);
    g.finish();
    let samples: Vec<_> = run::merged(&uwb, &vo.samples, &cfg).collect();
    c.bench_function("pipeline_per_sample", |b| {
        let mut p = Pipeline::new(Method::SelfCorrective, &cfg, &plan, false);
        let mut out = Outputs::default();
        let mut k = 0usize;
        let mut offset = 0.0;
        b.iter(|| {
            if k == samples.len() {
                k = 0;
                offset += samples.last().map_or(0.0, |s| s.t_s()) + 1.0;
            }
            let mut s = samples[k];
            match &mut s {
                scfuse_core::Sample::Uwb(u) => u.t_s += offset,
                scfuse_core::Sample::Vo(v) => v.t_s += offset,
            }
            k += 1;
            p.push(&s, &mut out);
            out.clear();
        })
    });
}

/// One long hover on dense UWB (2 minutes at 90 Hz, VO at 200 Hz, still) through
/// `self-corrective`, with `correction.hover_anchor` off and on: the anchor's cost per fix
/// must not grow with the hover.
fn long_hover(c: &mut Criterion) {
    let (plan, at) = (vec![p2(1000.0, 0.0), p2(4000.0, 0.0)], p2(1000.0, 0.0));
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let uwb: Vec<_> = (0..120 * 90)
        .map(|i| {
            let noise = p2(rng.gen_range(-100.0..100.0), rng.gen_range(-100.0..100.0));
            UwbSample::at(f64::from(i) / 90.0, at + noise)
        })
        .collect();
    let vo = VoLog {
        samples: (0..120 * 200)
            .map(|i| VoSample::at(f64::from(i) / 200.0, at + p2(40.0, 0.0)))
            .collect(),
        has_reset: false,
    };
    let mut g = c.benchmark_group("long_hover");
    g.throughput(Throughput::Elements((uwb.len() + vo.samples.len()) as u64));
    g.sample_size(10);
    for anchor in [false, true] {
        let mut cfg = Config::default();
        cfg.correction.hover_anchor = anchor;
        let name = if anchor { "anchor_on" } else { "anchor_off" };
        bench_replay(&mut g, name, &cfg, &plan, &uwb, &vo);
    }
    g.finish();
}

criterion_group!(benches, ekf_step, detector_insert, pipeline, long_hover);
criterion_main!(benches);
