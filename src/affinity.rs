//! Where `fuse`'s helper threads run.
//!
//! `fuse` runs the pipeline on one thread, the critical path, beside two reader threads
//! and a writer thread that between them do nearly as much work (README, "Performance").
//! Left to the scheduler on a 2-CPU machine, the helpers land on the fusing thread's CPU
//! now and then and take it away from the pipeline. So the helpers keep off one of the
//! CPUs the process may use (the lowest), and the fusing thread, which is not pinned,
//! then has that CPU mostly to itself. Nothing is bound to a single CPU: two runs at once
//! still spread over the machine, their fusing threads free to go anywhere. With fewer
//! than two CPUs allowed (`taskset -c 0`, say), off Linux, or with `fuse --no-affinity`,
//! nothing is restricted. The output never depends on it.
//!
//! This only pays where the fusing thread does more than the helpers: the methods that
//! work at every VO sample ([`pipeline_bound`]). On the 12-minute flight, callgrind
//! (README, "Performance") counts 231 M instructions on the fusing thread for
//! `self-corrective`, 354 M for `hybrid` and 1,303 M for `fusion-direct`, against about
//! 199 M for the readers and the writer together; `fusion-avg` and `ctra-uwb` take 112–124 M
//! against 142 M, `vo` and `uwb` 32–44 M against 142–188 M. For those the helpers would
//! crowd onto one CPU with more work than the fusing thread, and `fuse --method vo` was
//! slower so (the figures are in docs/performance-history.md).

use scfuse_core::Method;

/// Whether `method`'s fusing thread outworks the readers and the writer: filtering or
/// detecting at every VO sample (see the module's figures).
pub fn pipeline_bound(method: Method) -> bool {
    matches!(
        method,
        Method::SelfCorrective | Method::Hybrid | Method::FusionDirect
    )
}

/// The CPUs the helpers may use, of the `allowed` ones (ascending): all but the first;
/// `None` (no restriction) for fewer than two.
pub fn helper_cpus(allowed: &[usize]) -> Option<&[usize]> {
    allowed.get(1..).filter(|rest| !rest.is_empty())
}

/// Where the helper threads of one run may go.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Helpers {
    cpus: Option<Vec<usize>>,
}

impl Helpers {
    /// Anywhere (`fuse --no-affinity`).
    pub fn anywhere() -> Self {
        Self::default()
    }

    /// Off the lowest of the CPUs the calling thread may use ([`helper_cpus`]).
    pub fn off_one_cpu() -> Self {
        Self {
            cpus: helper_cpus(&allowed_cpus()).map(<[usize]>::to_vec),
        }
    }

    /// Restricts the calling thread, a helper at its start. Where the system refuses, the
    /// thread stays where it may run now: the run is only slower, never different.
    pub fn enter(&self) {
        #[cfg(target_os = "linux")]
        if let Some(cpus) = &self.cpus {
            let mut set = rustix::thread::CpuSet::new();
            cpus.iter().for_each(|&c| set.set(c));
            let _ = rustix::thread::sched_setaffinity(None, &set);
        }
    }
}

/// The CPUs the calling thread may use, ascending (none known off Linux).
pub fn allowed_cpus() -> Vec<usize> {
    #[cfg(target_os = "linux")]
    if let Ok(set) = rustix::thread::sched_getaffinity(None) {
        return (0..rustix::thread::CpuSet::MAX_CPU)
            .filter(|&c| set.is_set(c))
            .collect();
    }
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_leave_the_lowest_cpu_when_there_are_two_or_more() {
        assert_eq!(helper_cpus(&[]), None);
        assert_eq!(helper_cpus(&[3]), None);
        assert_eq!(helper_cpus(&[0, 1]), Some(&[1][..]));
        assert_eq!(helper_cpus(&[2, 5, 7]), Some(&[5, 7][..]));
    }

    /// A helper thread that enters is restricted to every allowed CPU but the lowest, and
    /// the thread that planned it keeps all of them.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_helper_thread_runs_off_the_lowest_cpu() {
        let allowed = allowed_cpus();
        assert!(!allowed.is_empty(), "sched_getaffinity gave no CPU");
        let h = Helpers::off_one_cpu();
        assert_eq!(h.cpus.as_deref(), helper_cpus(&allowed));
        let inside = std::thread::spawn(move || {
            h.enter();
            allowed_cpus()
        })
        .join()
        .expect("helper thread");
        let want = helper_cpus(&allowed).map_or(allowed.clone(), <[usize]>::to_vec);
        assert_eq!(inside, want);
        assert_eq!(allowed_cpus(), allowed);
    }
}
