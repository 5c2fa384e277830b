//! Reading and writing files for the commands: every error names the path.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use scfuse_core::io::{self, PlanStop, TruthSample, VoLog};
use scfuse_core::{Config, UwbSample};

/// Whether an input of this command has taken standard input ([`take_stdin`]).
static STDIN_TAKEN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Takes standard input for an input named `-`, once per command: a second input on it
/// would read an empty file, or the first input's rest, without a word. The commands
/// that list their inputs say which two first ([`one_stdin`]); this holds for every
/// command, whatever it reads.
pub fn take_stdin() -> Result<()> {
    if STDIN_TAKEN.swap(true, std::sync::atomic::Ordering::SeqCst) {
        anyhow::bail!(
            "-: standard input was read already, by another input of this command: only one input can be -; give the others files"
        );
    }
    Ok(())
}

/// Reads a file as UTF-8 text (`-` is standard input, [`take_stdin`]).
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    Ok(scfuse_core::csv::utf8(&path.display().to_string(), &bytes)?.to_string())
}

/// The bytes of a file (`-`: standard input, once).
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let name = path.display().to_string();
    if name == "-" {
        take_stdin()?;
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut b)
            .context("reading standard input")?;
        Ok(b)
    } else {
        std::fs::read(path).with_context(|| format!("{name}: cannot read"))
    }
}

fn named<T>(path: &Path, f: impl FnOnce(&str, &str) -> Result<T, scfuse_core::Error>) -> Result<T> {
    let text = read_text(path)?;
    Ok(f(&path.display().to_string(), &text)?)
}

pub fn plan(path: &Path) -> Result<Vec<PlanStop>> {
    named(path, io::read_plan)
}

pub fn uwb(path: &Path) -> Result<Vec<UwbSample>> {
    named(path, io::read_uwb)
}

pub fn vo(path: &Path) -> Result<VoLog> {
    named(path, io::read_vo)
}

/// [`uwb`] keeping rows whose time goes back (`scfuse inspect` counts them).
pub fn uwb_any_order(path: &Path) -> Result<Vec<UwbSample>> {
    named(path, |f, t| io::read_uwb_with(f, t, io::Backwards::Keep))
}

/// [`vo`] keeping rows whose time goes back (`scfuse inspect` counts them).
pub fn vo_any_order(path: &Path) -> Result<VoLog> {
    named(path, |f, t| io::read_vo_with(f, t, io::Backwards::Keep))
}

pub fn truth(path: &Path) -> Result<Vec<TruthSample>> {
    named(path, io::read_truth)
}

/// The configuration a command's `--config` files make, layered in order, each over those
/// before (`Config::from_toml_layers`); with none, the defaults.
pub fn config(paths: &[PathBuf]) -> Result<Config> {
    let texts = paths
        .iter()
        .map(|p| Ok((p.display().to_string(), read_text(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let layers: Vec<(&str, &str)> = texts
        .iter()
        .map(|(o, t)| (o.as_str(), t.as_str()))
        .collect();
    Ok(Config::from_toml_layers(&layers)?)
}

/// Creates the output folder `dir` of a command that writes several files, before any
/// work: a path that is taken by a file fails here, in one line, not after a run of
/// minutes whose results it then cannot hold.
pub fn out_folder(dir: &Path) -> Result<()> {
    if dir.as_os_str() == "-" {
        anyhow::bail!(
            "-: expected a folder for the outputs, not standard output (it holds one file)"
        );
    }
    if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        anyhow::bail!(
            "{}: expected a folder for the outputs, found a file (or a device); name another",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))
}

/// Writes `text` to `path` (`-` is standard output), creating parent folders; a file is put
/// into place whole ([`crate::replace::write`]).
pub fn write(path: &Path, text: &str) -> Result<()> {
    if path.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())
            .context("writing standard output")?;
        return out.flush().context("writing standard output");
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create folder", dir.display()))?;
    }
    crate::replace::write(path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Where `path` points, for telling two paths to one file apart: the canonical path of
/// a file that exists, else its canonical folder joined with its name, else the absolute
/// path as written (standard streams, and devices and pipes, which several outputs may
/// share, as `--out /dev/null --stops /dev/null`: none).
fn identity(path: &Path) -> Option<std::path::PathBuf> {
    if path.as_os_str() == "-" || crate::replace::is_device(path) {
        return None;
    }
    std::fs::canonicalize(path)
        .or_else(|e| {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            match (
                dir.map_or_else(|| Path::new(".").canonicalize(), Path::canonicalize),
                path.file_name(),
            ) {
                (Ok(d), Some(name)) => Ok(d.join(name)),
                _ => Err(e),
            }
        })
        .or_else(|_| std::path::absolute(path))
        .ok()
}

/// Refuses a command that names standard input (`-`) for two of its inputs, before it
/// reads any: the first to read it would take all of it ([`take_stdin`] stops the second
/// anyway, but cannot name the two options).
pub fn one_stdin(inputs: &[(&str, &Path)]) -> Result<()> {
    once_on_dash(inputs, "standard input", "only one input can read it")
}

/// Refuses two of `paths` named `-` (the standard stream `stream`), saying `why`.
fn once_on_dash(paths: &[(&str, &Path)], stream: &str, why: &str) -> Result<()> {
    let mut dash = paths.iter().filter(|(_, p)| p.as_os_str() == "-");
    if let (Some((a, _)), Some((b, _))) = (dash.next(), dash.next()) {
        anyhow::bail!("{a} and {b} both name {stream} (-): {why}; give the other a file");
    }
    Ok(())
}

/// Refuses a command whose outputs would overwrite one of its inputs or each other
/// (`fuse --vo vo.csv --out vo.csv` would replace the log with the fused rows), one that
/// names standard output for two outputs, and, by [`one_stdin`], one whose inputs name
/// standard input twice. Each path comes with the option that named it.
pub fn distinct_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<()> {
    one_stdin(inputs)?;
    once_on_dash(outputs, "standard output", "their lines would be mixed")?;
    for (k, &(out_opt, out)) in outputs.iter().enumerate() {
        let Some(id) = identity(out) else {
            continue;
        };
        let earlier = inputs.iter().chain(&outputs[..k]);
        if let Some((opt, _)) = earlier
            .into_iter()
            .find(|(_, p)| identity(p).as_ref() == Some(&id))
        {
            anyhow::bail!(
                "{out_opt} {} is also {opt}: it would be overwritten; write to another file",
                out.display()
            );
        }
    }
    Ok(())
}
