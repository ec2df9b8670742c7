//! Where a published result comes from: the commit of the working tree it was made in, and the
//! sha256 of the data, networks and configs behind it (the study pages under docs/studies/ record both with every figure).

use std::path::{Path, PathBuf};
use std::process::Command;

use sha2::{Digest, Sha256};

use crate::error::{io_err, Result};

/// The sha256 of the file at `path`, in lower-case hex (read in blocks, never whole).
pub fn sha256_file(path: &Path) -> Result<String> {
    let mut file = std::fs::File::open(path).map_err(io_err(path))?;
    let mut hasher = Sha256::new();
    std::io::copy(&mut file, &mut hasher).map_err(io_err(path))?;
    Ok(hasher.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The commit checked out in `dir` (`git rev-parse HEAD`), with `-dirty` when tracked files differ
/// from it; `None` outside a git checkout or without git.
pub fn git_commit(dir: &Path) -> Option<String> {
    let git = |args: &[&str]| Command::new("git").args(args).current_dir(dir).output().ok().filter(|o| o.status.success());
    let head = String::from_utf8(git(&["rev-parse", "HEAD"])?.stdout).ok()?.trim().to_string();
    let dirty = !git(&["status", "--porcelain", "--untracked-files=no"])?.stdout.is_empty();
    Some(if dirty { format!("{head}-dirty") } else { head })
}

/// A Markdown list: the commit of the current directory, then each labelled file's sha256
/// (a missing file is an error naming it: a result must not cite an input that is not there).
pub fn provenance_markdown(files: &[(String, PathBuf)]) -> Result<String> {
    let commit = git_commit(Path::new(".")).unwrap_or_else(|| "unknown (not a git checkout)".into());
    let mut md = format!("- analysis made at commit `{commit}`\n");
    for (label, path) in files {
        md.push_str(&format!("- {label}: `{}`, sha256 `{}`\n", path.display(), sha256_file(path)?));
    }
    Ok(md)
}

/// The inputs every MN result depends on, labelled for [`provenance_markdown`]: the Pre-data
/// set's two files (`prefix.ron`, `prefix.safetensors`), then each of `networks`.
pub fn dataset_and_networks(prefix: &Path, networks: &[(&str, &Path)]) -> Vec<(String, PathBuf)> {
    let mut inputs = vec![
        ("Pre-data set".to_string(), prefix.with_extension("ron")),
        ("Pre-data set".to_string(), prefix.with_extension("safetensors")),
    ];
    inputs.extend(networks.iter().map(|(label, path)| (label.to_string(), path.to_path_buf())));
    inputs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_the_standard_test_vector_and_names_a_missing_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("abc");
        std::fs::write(&path, "abc").unwrap();
        assert_eq!(sha256_file(&path).unwrap(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let err = sha256_file(&dir.path().join("missing.safetensors")).unwrap_err().to_string();
        assert!(err.contains("missing.safetensors"), "{err}");
        let md = provenance_markdown(&[("input".into(), path)]).unwrap();
        assert!(md.contains("sha256 `ba7816bf") && md.starts_with("- analysis made at commit `"), "{md}");
    }
}
