//! Helpers shared by the benchmarks (and the soak test, which includes this file): process
//! memory from `/proc`, and a simulated flight written as SPEC §3 files.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

/// A `/proc/PID/status` figure in KiB (`key` is e.g. `VmRSS` or `VmHWM`); `pid` may be
/// `self`. `None` where `/proc` is not there.
pub fn status_kib(pid: &str, key: &str) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.strip_prefix(key).is_some_and(|r| r.starts_with(':')))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// Writes `plan.csv`, `uwb.csv` and `vo.csv` (world-frame VO) of `logs` into `dir`.
pub fn write_logs(dir: &Path, logs: &scfuse_sim::SimLogs) -> [PathBuf; 3] {
    use scfuse_core::io;
    std::fs::create_dir_all(dir).unwrap();
    let paths = [
        dir.join("plan.csv"),
        dir.join("uwb.csv"),
        dir.join("vo.csv"),
    ];
    std::fs::write(&paths[0], io::write_plan(&logs.plan)).unwrap();
    std::fs::write(&paths[1], io::write_uwb(&logs.uwb)).unwrap();
    std::fs::write(&paths[2], io::write_vo(&logs.vo.samples, logs.vo.has_reset)).unwrap();
    paths
}
