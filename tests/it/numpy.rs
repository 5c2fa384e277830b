//! The other side of issue 6's benchmark (`cargo bench --bench versus_numpy`): the plain
//! numpy implementation in `bench/numpy_fuse.py` must be the same pipeline as `scfuse
//! fuse`, or the ratio the README states compares two different computations. The
//! benchmark checks it on the 12-minute flight; this test checks it on every `cargo test`,
//! on shorter flights of both cases (the worst case corrects the VO, restarts the filter
//! and skips nothing; the best case seldom corrects), byte for byte.

use std::process::Command;

use crate::util::{fuse, require_python_module, stderr, Scratch};
use scfuse_core::io;
use scfuse_sim::{simulate, Case, Scenario};

#[test]
fn the_numpy_pipeline_of_the_benchmark_writes_the_same_bytes_as_fuse() {
    require_python_module("numpy");
    let root = env!("CARGO_MANIFEST_DIR");
    for (case, seed) in [(Case::Worst, 2), (Case::Best, 3)] {
        let d = Scratch::new(&format!("numpy-{case:?}-{seed}"));
        let logs = simulate(&Scenario::default(), case, seed);
        assert!(
            !logs.vo.has_reset,
            "the numpy pipeline reads world-frame VO only"
        );
        std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
        std::fs::write(d.path("uwb.csv"), io::write_uwb(&logs.uwb)).expect("uwb");
        std::fs::write(d.path("vo.csv"), io::write_vo(&logs.vo.samples, false)).expect("vo");
        let out = fuse(&d, &["--out", &d.s("fused.csv")]);
        assert!(out.status.success(), "{}", stderr(&out));
        let py = Command::new("python3")
            .arg(format!("{root}/bench/numpy_fuse.py"))
            .args(["plan.csv", "uwb.csv", "vo.csv", "fused_numpy.csv"].map(|f| d.s(f)))
            .output()
            .expect("run python3");
        assert!(py.status.success(), "{}", stderr(&py));
        let rust = std::fs::read_to_string(d.path("fused.csv")).expect("fused");
        let numpy = std::fs::read_to_string(d.path("fused_numpy.csv")).expect("numpy");
        // The flight has to exercise the pipeline: rows of both sources.
        assert!(rust.contains(",vo,") && rust.contains(",uwb,"), "{case:?}");
        if let Some(k) = rust.lines().zip(numpy.lines()).position(|(a, b)| a != b) {
            panic!(
                "{case:?} seed {seed}: row {k} differs: scfuse {:?}, numpy {:?}",
                rust.lines().nth(k),
                numpy.lines().nth(k)
            );
        }
        assert_eq!(rust.lines().count(), numpy.lines().count(), "{case:?}");
        assert_eq!(rust, numpy, "{case:?}");
    }
}
