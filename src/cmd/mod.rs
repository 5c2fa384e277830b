//! The subcommands (SPEC §13).

use anyhow::Result;
use clap::{Parser, Subcommand};

mod compare;
mod config;
mod demo;
mod eval;
mod fuse;
mod import;
mod inspect;
mod plan;
mod recorded;
mod simulate;
mod stream;
mod tune;

/// What `fuse` and `inspect` add to their word on a UWB too sparse for §5 to measure a
/// course at most fixes, under SPEC's initial course (README, "A facility's own axes").
const FEW_COURSES: &str = "with so few courses measured, SPEC's filter draws its course from \
    the positions, from ψ = 0 along x, and its run depends on the axes: ekf.init_course = \
    \"unknown\" holds none until one is measured (README, \"A facility's own axes\")";

/// [`FEW_COURSES`] as the end of a note or warning when `cfg` keeps SPEC's initial course
/// and `few` holds; empty otherwise.
fn few_courses(cfg: &scfuse_core::Config, few: bool) -> String {
    let spec = cfg.ekf.init_course == scfuse_core::config::InitCourse::Zero;
    if few && spec {
        format!("; {FEW_COURSES}")
    } else {
        String::new()
    }
}

/// Self-corrective UWB + visual-odometry fusion for indoor drones.
#[derive(Parser, Debug)]
#[command(name = "scfuse", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The paper's experiment on the simulated lab testbed: Table 1, figures, report.
    Demo(demo::Args),
    /// Simulate a flight of the lab testbed and write its logs.
    Simulate(simulate::Args),
    /// Real time: records from stdin or UDP in, NDJSON and MAVLink out.
    Stream(stream::Args),
    /// Replay UWB and VO logs through one method.
    Fuse(fuse::Args),
    /// Convert a real log (Pozyx, T265, raw ranges, any CSV) to a SPEC §3 file.
    Import(import::Args),
    /// What a pair of logs holds before fusion: rates, gaps, noise, sessions, delay, frame, plan fit.
    Inspect(inspect::Args),
    /// Derive a flight plan from motion-capture truth.
    Plan(plan::Args),
    /// Evaluate a fused output against truth (SPEC §10 metrics).
    Eval(eval::Args),
    /// Every method of the paper's Table 1 on recordings with truth, side by side.
    Compare(compare::Args),
    /// Search α, β, γ, K1, K2, the Q/R readings and k_sig on simulated trials or logs with truth.
    // Boxed: its lists make it the largest variant by far.
    Tune(Box<tune::Args>),
    /// Print or check the configuration.
    Config(config::Args),
}

impl Cli {
    /// Whether the command's standard output is a result a reader may stop taking
    /// (`| head`), not a live feed: every command but `stream`, whose consumer going away
    /// is an error worth a message (README, "On the drone").
    pub fn output_may_be_cut(&self) -> bool {
        !matches!(self.command, Command::Stream(_))
    }
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Stream(a) => stream::run(a),
        Command::Fuse(a) => fuse::run(a),
        Command::Import(a) => import::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Tune(a) => tune::run(*a),
        Command::Config(a) => config::run(a),
    }
}
