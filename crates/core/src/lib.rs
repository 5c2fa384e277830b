//! # scfuse-core
//!
//! The algorithms of scfuse, a reproduction and extension of González-Castaño et al.,
//! "Self-Corrective Sensor Fusion for Drone Positioning in Indoor Facilities", IEEE Access
//! 2021 (DOI 10.1109/ACCESS.2020.3048194), as pure streaming state machines: no I/O, no
//! clock, no global random numbers. `../shared/SPEC.md` (§ below) settles what the paper
//! leaves open.
//!
//! | paper | module |
//! |---|---|
//! | A. independent CTRA EKF on UWB | [`ekf`], [`derive`](mod@derive), [`filter`] |
//! | B. stream clustering (Algorithm 1) | [`detector`] |
//! | C. cumulative correction, output selection | [`methods::SelfCorrective`], [`frame`] |
//! | baselines of Table 1, `hybrid` | [`methods`] |
//! | files (SPEC §3), errors (§9) | [`io`], [`csv`], [`error`] |
//! | metrics (§10) | [`metrics`] |
//! | real logs: importers, multilateration | [`import`], [`multilat`] |
//! | time and frame alignment (§2, §7.3) | [`align`], [`run::prepare`] |
//! | real-time records (§13 stream) | [`stream`] |
//! | what a pair of logs holds (beyond SPEC) | [`inspect`](mod@inspect) |
//!
//! ```
//! use scfuse_core::{config::{Config, Method}, io, run};
//! let plan: Vec<_> = io::read_plan("plan.csv", "0,0\n1000,0\n")?.iter().map(|s| s.p_mm).collect();
//! let uwb = io::read_uwb("uwb.csv", "t_s,x_mm,y_mm\n0.0,3,-2\n0.04,1,2\n")?;
//! let vo = io::read_vo("vo.csv", "t_s,x_mm,y_mm\n0.0,0,0\n0.005,0,0\n")?;
//! let out = run::replay(Method::SelfCorrective, &Config::default(), &plan, &uwb, &vo);
//! assert!(!out.estimates.is_empty());
//! # Ok::<(), scfuse_core::error::Error>(())
//! ```
#![warn(missing_docs)]

pub mod align;
pub mod config;
pub mod csv;
pub mod derive;
pub mod detector;
pub mod ekf;
pub mod error;
pub mod filter;
pub mod frame;
pub mod import;
pub mod inspect;
pub mod io;
pub mod methods;
pub mod metrics;
pub mod multilat;
pub mod run;
pub mod stream;
pub mod types;
pub mod whole;

pub use config::{Config, Method};
pub use error::Error;
pub use types::{
    p2, Estimate, Event, EventKind, Outputs, Sample, Source, StopRecord, StopSource, UwbSample,
    VoSample, P2,
};
