//! Recorded flights with truth on the command line (`tune`, `compare`): one given file by
//! file, or folders of them.

use std::path::PathBuf;

use anyhow::Result;
use scfuse_core::{Config, Method};
use scfuse_sim::SimLogs;

/// The recordings of a command: `--plan` with `--uwb`, `--vo` and `--truth`, or each
/// `--recording DIR`.
#[derive(clap::Args, Debug)]
pub struct Recorded {
    /// A recording's plan, with --uwb, --vo and --truth.
    #[arg(long, requires_all = ["uwb", "vo", "truth"])]
    pub plan: Option<PathBuf>,
    /// The recording's UWB log.
    #[arg(long, requires = "plan")]
    pub uwb: Option<PathBuf>,
    /// The recording's VO log.
    #[arg(long, requires = "plan")]
    pub vo: Option<PathBuf>,
    /// The recording's truth.
    #[arg(long, requires = "plan")]
    pub truth: Option<PathBuf>,
    /// A folder holding a recording's `plan.csv`, `uwb.csv`, `vo.csv` and `truth.csv` (as
    /// `scfuse simulate --out` writes them). Repeat it for each recording; all are scored
    /// together.
    #[arg(long = "recording", value_name = "DIR", conflicts_with = "plan")]
    pub recordings: Vec<PathBuf>,
}

/// One recording: its name in messages and its logs.
pub struct Recording {
    pub name: String,
    pub logs: SimLogs,
}

impl Recorded {
    /// Each recording's name and files (plan, UWB, VO, truth); none when no recording was
    /// given.
    fn files(&self) -> Vec<(String, [PathBuf; 4])> {
        if let (Some(plan), Some(uwb), Some(vo), Some(truth)) =
            (&self.plan, &self.uwb, &self.vo, &self.truth)
        {
            let files = [plan, uwb, vo, truth].map(Clone::clone);
            return vec![("the recording".to_string(), files)];
        }
        self.recordings
            .iter()
            .map(|d| {
                let files = ["plan.csv", "uwb.csv", "vo.csv", "truth.csv"].map(|f| d.join(f));
                (format!("the recording {}", d.display()), files)
            })
            .collect()
    }

    /// The recordings as they were given, flag by flag (for a report's command).
    pub fn flags(&self) -> Vec<(&'static str, &PathBuf)> {
        let given = [
            ("--plan", &self.plan),
            ("--uwb", &self.uwb),
            ("--vo", &self.vo),
            ("--truth", &self.truth),
        ];
        given
            .into_iter()
            .filter_map(|(f, p)| p.as_ref().map(|p| (f, p)))
            .chain(self.recordings.iter().map(|d| ("--recording", d)))
            .collect()
    }

    /// Every file of every recording.
    pub fn paths(&self) -> Vec<PathBuf> {
        self.files().into_iter().flat_map(|(_, f)| f).collect()
    }

    /// Reads every recording (a bad file stops with its own error) and says on stderr what
    /// `fuse` would warn of its preparation and its opening seconds (a fitted VO frame
    /// that explains little, a rotated one, a UWB delay left in it): once, as every run on
    /// it would meet the same.
    pub fn load(&self, cfg: &Config) -> Result<Vec<Recording>> {
        let files = self.files();
        if let Some((_, [plan, uwb, vo, truth])) = files.first() {
            crate::files::one_stdin(&[
                ("--plan", plan.as_path()),
                ("--uwb", uwb.as_path()),
                ("--vo", vo.as_path()),
                ("--truth", truth.as_path()),
            ])?;
        }
        files
            .into_iter()
            .map(|(name, [plan, uwb, vo, truth])| {
                let logs = SimLogs {
                    plan: crate::files::plan(&plan)?,
                    truth: crate::files::truth(&truth)?,
                    uwb: crate::files::uwb(&uwb)?,
                    vo: crate::files::vo(&vo)?,
                    anchor_loss: vec![],
                    vo_loss_scale: 1.0,
                };
                let warnings = scfuse_core::run::opening_warnings(
                    Method::SelfCorrective,
                    cfg,
                    &logs.uwb,
                    &logs.vo,
                );
                for w in warnings {
                    say!("scfuse: warning: {name}: {w}");
                }
                if let Some(w) = truth_clock_warning(cfg, &logs) {
                    say!("scfuse: warning: {name}: {w}");
                }
                Ok(Recording { name, logs })
            })
            .collect()
    }
}

/// What to say when the UWB log, its configured delay taken off, runs a second or more
/// behind or ahead of the truth ([`scfuse_core::metrics::lag_warning`]): a truth on
/// another clock, which would score every setting against the wrong moments. The raw
/// fixes have no filter's lag, and a UWB's own latency is under a second.
fn truth_clock_warning(cfg: &Config, logs: &SimLogs) -> Option<String> {
    let d = cfg.time.uwb_delay();
    let fixes = logs.uwb.iter().map(|u| (u.t_s - d, u.p_world_mm));
    let lag = scfuse_core::metrics::lag_to_truth(fixes, &logs.truth)?;
    scfuse_core::metrics::lag_warning(&lag, "the UWB log")
}

/// What the scores of `recordings` were taken on, for messages.
pub fn described(recordings: &[Recording]) -> String {
    match recordings {
        [one] => one.name.clone(),
        more => format!("{} recordings", more.len()),
    }
}
