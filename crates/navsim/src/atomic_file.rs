//! Atomic file output, the one way navsim writes files: into a temporary file in the target's
//! directory ([`tempfile`]), flushed to disk (`fsync`), then renamed over the target. A crash or
//! an error never leaves a half-written file and never destroys the previous version; without the
//! fsync a power cut after the rename could leave an empty file under the final name.

use std::io::Write;
use std::path::Path;

/// Fills a temporary sibling of `path` through its *path* with `fill` (for writers that open the
/// file themselves, such as plotters' backends), fsyncs it and renames it to `path`, creating
/// the parent directories first. The temporary file keeps `path`'s extension (some writers pick
/// the format by it) and is removed when anything fails. `io_error` turns this helper's own I/O
/// failures into the caller's error type, so that the caller can name the file.
pub fn write_via_path<E>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl FnOnce(std::io::Error) -> E,
) -> Result<(), E> {
    let temp = match temp_sibling(path) {
        Ok(temp) => temp,
        Err(e) => return Err(io_error(e)),
    };
    fill(temp.path())?;
    // The writer may have replaced the file at this path: sync what is there now.
    let synced = std::fs::File::open(temp.path()).and_then(|f| f.sync_all());
    synced.and_then(|()| temp.persist(path).map(drop).map_err(|e| e.error)).map_err(io_error)
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename), creating the parent
/// directories first.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut temp = temp_sibling(path)?;
    temp.write_all(bytes)?;
    temp.as_file().sync_all()?;
    temp.persist(path).map(drop).map_err(|e| e.error)
}

/// An empty temporary file beside `path`, named `.STEM.tmp-XXXXXX.EXT`.
fn temp_sibling(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => {
            std::fs::create_dir_all(dir)?;
            dir
        }
        None => Path::new("."),
    };
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let suffix = path.extension().and_then(|s| s.to_str()).map(|e| format!(".{e}")).unwrap_or_default();
    tempfile::Builder::new().prefix(&format!(".{stem}.tmp-")).suffix(&suffix).tempfile_in(dir)
}
