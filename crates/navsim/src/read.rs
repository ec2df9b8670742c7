//! Reading input files with a size limit, so that an absurd file is a clear error rather than
//! minutes of parsing or an allocation failure.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The largest map or task file (RON, YAML) navsim reads: a map at the vertex caps
/// ([`crate::map::MAX_MAP_VERTICES`]) is about 5 MB of RON.
pub const MAX_TEXT_FILE_BYTES: u64 = 64 << 20;

/// The largest occupancy image navsim reads: a 16-bit PGM at the side cap
/// ([`crate::map_server::MAX_SIDE`]) is 32 MiB.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// The bytes of `path`, or [`Error::FileTooLarge`] past `limit` (checked while reading, so a
/// file that grows or a pipe cannot get past it either).
pub(crate) fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let io = |source| Error::Io { file: path.to_path_buf(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(Error::FileTooLarge { file: path.to_path_buf(), limit });
    }
    Ok(bytes)
}

/// [`read_bounded`] with [`MAX_TEXT_FILE_BYTES`], as UTF-8.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bounded(path, MAX_TEXT_FILE_BYTES)?;
    String::from_utf8(bytes)
        .map_err(|e| Error::Io { file: path.to_path_buf(), source: std::io::Error::new(std::io::ErrorKind::InvalidData, e) })
}
