//! Atomic file output: a failed run never leaves a half-written file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A temporary sibling of `path` that keeps its extension (`dir/.name.tmp.ext`), so that tools
/// choosing a format by extension still work.
pub fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = match name.rsplit_once('.') {
        Some((stem, ext)) => format!(".{stem}.tmp.{ext}"),
        None => format!(".{name}.tmp"),
    };
    path.with_file_name(tmp)
}

/// Writes `bytes` to `path` atomically: into a temporary sibling first, then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    let tmp = temporary_sibling(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, path),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// [`write_atomic`] for an output file: a failure becomes an [`OutputError::Io`](crate::OutputError::Io)
/// naming `path`.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<(), crate::OutputError> {
    write_atomic(path, bytes).map_err(|source| crate::OutputError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("mps-fsw-out-{}", std::process::id()));
        let path = dir.join("a.csv");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert!(!temporary_sibling(&path).exists());
        assert_eq!(temporary_sibling(&path).file_name().unwrap(), ".a.tmp.csv");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
