//! Putting a finished output file into place.
//!
//! Every output file is written to a temporary file beside the target ([`temp_path`]) and
//! moved into place only when it is complete, in one step: a reader sees the previous file
//! or the new one, never a part. The streaming `fuse` writes its temporary files as it
//! goes; every other output goes through [`write()`]. Tested through `fuse`
//! (tests/it/cli.rs).
//!
//! An output that is not a file ([`staged`]: `/dev/null`, `/dev/stdout`, a named pipe) is
//! written straight to, since a rename would replace the device itself (as root, `--out
//! /dev/null` once left a regular file at `/dev/null`, which every program on the machine
//! then wrote into and read from). A symbolic link to a file stays a link: the file it
//! points to is replaced.

use std::path::{Path, PathBuf};

/// An output written to a temporary file beside its destination, then moved into place
/// whole ([`replace`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Staged {
    pub tmp: PathBuf,
    pub dest: PathBuf,
}

/// Whether `path` names something that is neither a file nor a folder: a character or
/// block device, a FIFO or a socket, which no rename may take the place of, which holds
/// no previous output, and which several outputs may share.
pub fn is_device(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// How the output for `path` is written: staged ([`Staged`]) for a file or a path with
/// nothing there yet, `None` (straight to the path) for a device ([`is_device`]). A path
/// that names a file through symbolic links is replaced at the file, so that the links
/// stay; a folder is left to the rename, which refuses it.
pub fn staged(path: &Path) -> Option<Staged> {
    if is_device(path) {
        return None;
    }
    let dest = match std::fs::metadata(path) {
        Ok(m) if m.is_file() => std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        _ => path.to_path_buf(),
    };
    Some(Staged {
        tmp: temp_path(&dest),
        dest,
    })
}

/// The temporary file beside `path` that becomes it.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}.partial", std::process::id()))
}

/// Writes `bytes` to `path` in one step: to [`temp_path`], then [`replace`] (the temporary
/// file is removed if that fails); straight to a device ([`staged`]).
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let Some(Staged { tmp, dest }) = staged(path) else {
        return std::fs::write(path, bytes);
    };
    let r = std::fs::write(&tmp, bytes).and_then(|()| replace(&tmp, &dest));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Moves the complete file `tmp` to `dest` in one step.
///
/// Over an existing regular file on Linux the two are exchanged (`renameat2` with
/// `RENAME_EXCHANGE`) and the previous output, now at `tmp`, is removed, instead of a
/// rename over it: ext4 (`auto_da_alloc`) starts writing back a file renamed over another
/// before the rename returns, 3.5–4.6 ms for the 5.5 MB of the 12-minute flight's output
/// on the machine of the README, where the whole `fuse` takes 40–70 ms (`cargo bench
/// --bench versus_numpy` times both). That write-back only narrows the window in which a crash of
/// the machine leaves an empty file; nothing here is fsynced either way, and an output is
/// regenerated from its logs. Anywhere else, and when the exchange is refused (a file
/// system without it), a plain rename.
pub fn replace(tmp: &Path, dest: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    if std::fs::symlink_metadata(dest).is_ok_and(|m| m.is_file()) {
        use rustix::fs::{renameat_with, RenameFlags, CWD};
        if renameat_with(CWD, tmp, CWD, dest, RenameFlags::EXCHANGE).is_ok() {
            return std::fs::remove_file(tmp).map_err(|e| {
                std::io::Error::new(
                    e.kind(),
                    format!(
                        "written, but the previous file, moved to {}, cannot be removed: {e}",
                        tmp.display()
                    ),
                )
            });
        }
    }
    std::fs::rename(tmp, dest)
}
