//! Atomic file output: every file the package writes goes to a temporary sibling, is flushed to
//! disk, then renamed over the target, so a crash never leaves a half-written file and never
//! destroys the previous version.

use std::path::Path;

/// Writes `bytes` to `path` atomically (fsync before the rename), creating parent directories.
pub fn write(path: impl AsRef<Path>, bytes: &[u8]) -> std::io::Result<()> {
    atomic_output::write_bytes(path.as_ref(), bytes)
}

/// CSV text: a header row and one row per record, quoted where a cell needs it (the `csv` crate).
pub fn csv_text(header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(header).expect("writing to memory");
    for row in rows {
        writer.write_record(&row).expect("writing to memory");
    }
    String::from_utf8(writer.into_inner().expect("writing to memory")).expect("cells are UTF-8")
}

/// CSV text of serde rows, the header from the field names (the `csv` crate).
pub fn csv_rows<T: serde::Serialize>(rows: impl IntoIterator<Item = T>) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    for row in rows {
        writer.serialize(row).expect("plain rows serialise to memory");
    }
    String::from_utf8(writer.into_inner().expect("writing to memory")).expect("cells are UTF-8")
}

/// A value as pretty RON (the run directory's files).
pub fn to_ron<T: serde::Serialize>(value: &T) -> String {
    ron::ser::to_string_pretty(value, ron::ser::PrettyConfig::default()).expect("plain data serialises")
}

#[cfg(test)]
mod tests {
    #[test]
    fn write_replaces_whole_files_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("out.txt");
        super::write(&path, b"first").unwrap();
        super::write(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(std::fs::read_dir(path.parent().unwrap()).unwrap().count(), 1, "a temporary file was left behind");
    }
}
