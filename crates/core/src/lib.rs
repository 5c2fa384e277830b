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
//!
//! Sample by sample, as a companion computer drives it: [`methods::Pipeline`] is the state
//! machine that `scfuse fuse`, `scfuse stream` and the simulator's trials all run. Each
//! sample goes in with its own timestamp, in time order (SPEC §2); estimates and events
//! come out in [`Outputs`], which the caller drains. Here a drone hovers 3 s at the
//! first stop, flies 1 m in 4 s and hovers at the second, with a UWB fix every 40 ms
//! and a VO pose every 5 ms:
//!
//! ```
//! use scfuse_core::methods::Pipeline;
//! use scfuse_core::{p2, Config, EventKind, Method, Outputs, Sample, UwbSample, VoSample};
//!
//! let plan = [p2(0.0, 0.0), p2(1000.0, 0.0)];
//! let mut pipeline = Pipeline::new(Method::SelfCorrective, &Config::default(), &plan, false);
//! let (mut out, mut stops, mut last) = (Outputs::default(), 0, None);
//! for k in 0..2000 {
//!     let t_s = k as f64 * 0.005;
//!     let x_mm = ((t_s - 3.0) / 4.0).clamp(0.0, 1.0) * 1000.0;
//!     if k % 8 == 0 {
//!         // The UWB: noisy, here a fixed ±6 mm zig-zag.
//!         let wiggle = if k % 16 == 0 { 6.0 } else { -6.0 };
//!         pipeline.push(&Sample::Uwb(UwbSample::at(t_s, p2(x_mm + wiggle, -wiggle))), &mut out);
//!     }
//!     pipeline.push(&Sample::Vo(VoSample::at(t_s, p2(x_mm, 0.0))), &mut out);
//!     // Hand each estimate on (to the autopilot, a file) and look at the events.
//!     last = out.estimates.last().copied().or(last);
//!     stops += out.events.iter().filter(|e| matches!(e.kind, EventKind::Stop { .. })).count();
//!     out.clear();
//! }
//! pipeline.finish(&mut out);
//! stops += out.events.iter().filter(|e| matches!(e.kind, EventKind::Stop { .. })).count();
//! assert_eq!(stops, 2, "a stop event for each stop of the plan");
//! let p = last.expect("estimates").p_world_mm;
//! assert!((p - plan[1]).norm() < 30.0, "the last estimate is at the second stop: {p}");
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
pub mod noise_floor;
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
