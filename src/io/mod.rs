//! File formats at the edge of the program: problem files in, results out.
//! Degrees and named units live here; everything inside is SI and radians.

pub mod problem;
pub mod results;

use std::io::Write;
use std::path::Path;

/// A file's name without its extension, or `fallback` when it has none:
/// the default name of what is written from it.
pub fn file_stem(path: &Path, fallback: &str) -> String {
    path.file_stem().map_or_else(|| fallback.into(), |s| s.to_string_lossy().into_owned())
}

/// Writes `value` as pretty JSON to `path` atomically: a temporary file in
/// the same directory, flushed and then renamed over the target, so a
/// reader never sees a half-written file.
pub fn write_json_atomic<T: serde::Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    write_atomic(path, |f| {
        serde_json::to_writer_pretty(&mut *f, value).map_err(std::io::Error::other)?;
        f.write_all(b"\n")
    })
}

/// Writes `text` to `path` atomically (as [`write_json_atomic`]).
pub fn write_text_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
}

fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        body(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
