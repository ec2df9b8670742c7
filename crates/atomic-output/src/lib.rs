#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

use std::ffi::OsStr;
use std::io::Write;
use std::path::Path;

/// The marker between a temporary file's stem and its six random characters.
const TEMP_MARKER: &str = ".tmp-";
/// How many random characters `tempfile` puts into a name (its default).
const RANDOM_LEN: usize = 6;

/// Writes `bytes` to `path` atomically (temporary sibling, fsync, rename, directory synced),
/// creating the parent directories first.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut temp = temp_sibling(path)?;
    temp.write_all(bytes)?;
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|e| e.error)?;
    sync_parent(path)
}

/// Fills a temporary sibling of `path` through its *path* with `fill` (for writers that open the
/// file themselves, such as plotters' backends), fsyncs it and renames it to `path`, creating the
/// parent directories first. The temporary file keeps `path`'s extension (some writers pick the
/// format by it) and is removed when anything fails. `io_error` turns this function's own I/O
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
    synced.and_then(|()| temp.persist(path).map(drop).map_err(|e| e.error)).and_then(|()| sync_parent(path)).map_err(io_error)
}

/// Whether `name` is that of a temporary file these functions make (`.STEM.tmp-XXXXXX` with the
/// target's extension, if any): what a write killed before its rename leaves behind.
pub fn is_temp_file_name(name: &OsStr) -> bool {
    let Some(rest) = name.to_str().and_then(|n| n.strip_prefix('.')) else { return false };
    let Some(marker) = rest.rfind(TEMP_MARKER) else { return false };
    let tail = &rest[marker + TEMP_MARKER.len()..];
    let random = tail.split_once('.').map_or(tail, |(random, _extension)| random);
    random.len() == RANDOM_LEN && random.bytes().all(|b| b.is_ascii_alphanumeric())
}

/// An empty temporary file beside `path`, named `.STEM.tmp-XXXXXX.EXT`, with the permissions
/// `File::create` would give (tempfile's own are owner-only).
fn temp_sibling(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = parent(path);
    std::fs::create_dir_all(dir)?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let suffix = path.extension().and_then(|s| s.to_str()).map(|e| format!(".{e}")).unwrap_or_default();
    let prefix = format!(".{stem}{TEMP_MARKER}");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(&suffix).rand_bytes(RANDOM_LEN);
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666)); // the umask applies
    builder.tempfile_in(dir)
}

fn parent(path: &Path) -> &Path {
    path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Syncs `path`'s directory, so that a rename into it is on disk too (a no-op where directories
/// cannot be opened, as on Windows).
fn sync_parent(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    std::fs::File::open(parent(path))?.sync_all()?;
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_nothing_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/b/policy.safetensors");
        write_bytes(&path, b"first").unwrap();
        write_bytes(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(names_in(path.parent().unwrap()), ["policy.safetensors"]);
    }

    #[cfg(unix)]
    #[test]
    fn files_get_the_permissions_file_create_gives() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (ours, plain) = (dir.path().join("ours.csv"), dir.path().join("plain.csv"));
        write_bytes(&ours, b"x").unwrap();
        std::fs::write(&plain, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&ours), mode(&plain));
    }

    #[test]
    fn a_failed_fill_keeps_the_old_file_and_removes_the_temporary_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("figure.png");
        write_bytes(&path, b"old").unwrap();
        let mut seen = None;
        let result: Result<(), String> = write_via_path(
            &path,
            |temp| {
                seen = Some(temp.to_path_buf());
                std::fs::write(temp, b"half").unwrap();
                Err("the backend failed".into())
            },
            |e| e.to_string(),
        );
        assert_eq!(result.unwrap_err(), "the backend failed");
        let temp = seen.unwrap();
        assert_eq!(temp.extension().unwrap(), "png", "the writer picks its format by the extension");
        assert!(is_temp_file_name(temp.file_name().unwrap()), "{}", temp.display());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(names_in(dir.path()), ["figure.png"]);
    }

    #[test]
    fn temp_names_are_told_from_every_other_name() {
        let dir = tempfile::tempdir().unwrap();
        for target in ["summary.ron", "weights.safetensors", "no_extension", "two.dots.csv", ".hidden"] {
            let temp = temp_sibling(&dir.path().join(target)).unwrap();
            assert!(is_temp_file_name(temp.path().file_name().unwrap()), "{}", temp.path().display());
        }
        for other in
            ["summary.ron", ".tmp-notes.txt", "x.tmp-Ab12Cd.ron", ".x.tmp-Ab12C.ron", ".x.tmp-Ab12Cd7", ".x.tmp-Ab_2Cd", ".tmpW2P4Sw"]
        {
            assert!(!is_temp_file_name(other.as_ref()), "{other}");
        }
    }
}
