//! What several commands check of the paths they are given.

use std::path::{Path, PathBuf};

/// Whether `a` and `b` name the same file (`b` need not exist yet).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let canonical = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = directory_of(p).canonicalize().ok()?;
        Some(parent.join(p.file_name()?))
    };
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// The directory a file at `path` is written in (`.` for a bare file name).
pub fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// An error unless a file can be written at `path` as far as its directory goes: the
/// directory exists and `path` is not one. Checked before minutes of rendering or
/// measuring rather than after.
pub fn check_writable(path: &Path) -> anyhow::Result<()> {
    let dir = directory_of(path);
    if !dir.is_dir() {
        anyhow::bail!(
            "{}: the directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        anyhow::bail!("{}: is a directory", path.display());
    }
    Ok(())
}
