//! Every file format of the program, at the bottom of the crate: problem
//! files in ([`problem`]), results ([`results`], the shooting report
//! included), sweep files and summaries ([`sweep`]), requirement curves
//! ([`requirement`]), comparisons
//! ([`compare`]) and benchmarks ([`bench`](mod@bench)) out. Degrees and
//! named units live here; everything inside the program is SI and radians.
//!
//! This module depends on nothing above the model types. Files are written
//! atomically (a temporary file in the same directory, renamed over the
//! target) and read through one reader per format that checks the schema
//! tag and names the file, the JSON path and the reason of every error.

pub mod bench;
pub mod compare;
pub mod dispersions;
pub mod finite;
pub mod problem;
pub mod requirement;
pub mod results;
pub mod status;
pub mod sweep;

use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused.
    #[error("{path}: {action}: {cause}")]
    Io {
        /// The file.
        path: String,
        /// What was tried (`cannot read`, `cannot write`, ...).
        action: &'static str,
        /// Cause (part of the message, not a chained source, so that a
        /// printed chain does not say it twice).
        cause: std::io::Error,
    },
    /// The content is not what the format requires, at a JSON path.
    #[error("{path}: {at}: {reason}")]
    Format {
        /// The file.
        path: String,
        /// JSON path inside it (`$` for the whole file).
        at: String,
        /// What is wrong.
        reason: String,
    },
}

impl FileError {
    /// A format error in `path` at JSON path `at`.
    pub fn format(path: &Path, at: &str, reason: impl Into<String>) -> Self {
        FileError::Format { path: path.display().to_string(), at: at.into(), reason: reason.into() }
    }
}

/// A file's name without its extension, or `fallback` when it has none:
/// the default name of what is written from it.
pub fn file_stem(path: &Path, fallback: &str) -> String {
    path.file_stem().map_or_else(|| fallback.into(), |s| s.to_string_lossy().into_owned())
}

/// The largest file any command reads, bytes: a database of a hundred
/// tables of a million values fits; `/dev/zero` or a stray disk image
/// does not.
pub const MAX_INPUT_BYTES: u64 = 512 << 20;

/// Reads a whole text file: a regular file (a symlink to one is followed)
/// of at most [`MAX_INPUT_BYTES`], never a device, a FIFO or a directory,
/// which could be read without end.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    read_bounded(path, MAX_INPUT_BYTES).map_err(|source| FileError::Io {
        path: path.display().to_string(),
        action: "cannot read",
        cause: source,
    })
}

/// [`read_text`] with the limit `limit` and a plain I/O error.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    if meta.len() > limit {
        return Err(std::io::Error::other(format!("{} bytes, more than the limit of {limit}", meta.len())));
    }
    let mut text = String::new();
    std::fs::File::open(path)?.take(limit + 1).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::other(format!("more than the limit of {limit} bytes")));
    }
    Ok(text)
}

/// The JSON path of a `serde_path_to_error` path (`$` for the root).
pub fn json_path(p: &serde_path_to_error::Path) -> String {
    let at = p.to_string();
    if at == "." || at.contains('?') {
        "$".into()
    } else {
        format!("$.{at}")
    }
}

/// Parses JSON text into `T`; an error names the JSON path.
pub fn parse_json<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, FileError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut *de)
        .map_err(|e| FileError::format(path, &json_path(e.path()), e.into_inner().to_string()))?;
    // Anything after the document is an error, not ignored.
    de.end().map_err(|e| FileError::format(path, "$", format!("after the JSON document: {e}")))?;
    Ok(value)
}

/// Reads a JSON file whose top-level `schema` must be `schema`, into `T`.
/// The schema is checked first, so a file of another kind is named as such
/// rather than by its first unexpected field.
pub fn read_schema<T: DeserializeOwned>(path: &Path, schema: &str) -> Result<T, FileError> {
    let text = read_text(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| FileError::format(path, "$", format!("not JSON: {e}")))?;
    let found = schema_of(&value);
    if found.as_deref() != Some(schema) {
        return Err(FileError::format(
            path,
            "$.schema",
            format!("expected \"{schema}\", found {}", found.map_or("none".into(), |s| format!("{s:?}"))),
        ));
    }
    parse_json(&text, path)
}

/// The `schema` tag of a parsed JSON document, when it has one.
pub fn schema_of(value: &serde_json::Value) -> Option<String> {
    value.get("schema").and_then(|s| s.as_str()).map(String::from)
}

/// Writes `value` as pretty JSON to `path` atomically: a temporary file in
/// the same directory, flushed and then renamed over the target, so a
/// reader never sees a half-written file.
pub fn write_json_atomic<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), FileError> {
    write_atomic(path, |f| {
        serde_json::to_writer_pretty(&mut *f, value).map_err(std::io::Error::other)?;
        f.write_all(b"\n")
    })
}

/// Writes `text` to `path` atomically (as [`write_json_atomic`]).
pub fn write_text_atomic(path: &Path, text: &str) -> Result<(), FileError> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
}

/// Where a write to `path` lands: `path` itself when it is new or a
/// regular file, a symlink's final target under the same rule (the link is
/// followed, never replaced), and nothing else: a device, a FIFO, a socket
/// or a directory is refused, since renaming a file over it would replace
/// it.
pub fn write_target(path: &Path) -> std::io::Result<PathBuf> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(path.to_path_buf()),
        Err(e) => Err(e),
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(target) if target.is_file() => Ok(target),
            Ok(target) => Err(std::io::Error::other(format!(
                "a link to {}, which is not a regular file",
                target.display()
            ))),
            Err(_) => Err(std::io::Error::other("a link to nothing; give the file itself")),
        },
        Ok(m) if m.is_file() => Ok(path.to_path_buf()),
        Ok(m) if m.is_dir() => Err(std::io::Error::other("a directory, not a file")),
        Ok(_) => Err(std::io::Error::other("not a regular file (a device, FIFO or socket)")),
    }
}

fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), FileError> {
    let err =
        |source| FileError::Io { path: path.display().to_string(), action: "cannot write", cause: source };
    let target = write_target(path).map_err(err)?;
    let dir = parent_dir(&target);
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(dir)?;
        let mut f = std::fs::File::create(&tmp)?;
        body(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// A 64-bit FNV-1a digest of `bytes` as 16 hex digits. It tells a stale
/// case file from a current one; it is not meant to resist forgery.
pub fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// `value` as compact JSON with every object's keys in sorted order, so
/// that two documents that differ only in key order read the same.
pub fn canonical_json(value: &serde_json::Value) -> String {
    fn write(v: &serde_json::Value, out: &mut String) {
        match v {
            serde_json::Value::Object(m) => {
                let mut keys: Vec<&String> = m.keys().collect();
                keys.sort();
                out.push('{');
                for (i, k) in keys.into_iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&serde_json::Value::from(k.as_str()).to_string());
                    out.push(':');
                    write(&m[k], out);
                }
                out.push('}');
            }
            serde_json::Value::Array(a) => {
                out.push('[');
                for (i, x) in a.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    write(x, out);
                }
                out.push(']');
            }
            other => out.push_str(&other.to_string()),
        }
    }
    let mut out = String::new();
    write(value, &mut out);
    out
}

/// Checks, before any work, that `out` can be written and would not
/// replace one of the `inputs`: a results file written over its own problem
/// file, or a solve whose output directory turns out to be read-only after
/// minutes of work, is refused up front. `dir` says whether `out` is a
/// directory (created here) or a file (its directory is created here).
pub fn check_output(out: &Path, inputs: &[&Path], dir: bool) -> Result<(), FileError> {
    let err = |reason: String| FileError::Io {
        path: out.display().to_string(),
        action: "cannot write",
        cause: std::io::Error::other(reason),
    };
    let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    };
    let out_abs = resolved(out);
    for input in inputs {
        if same(out, input) {
            return Err(err(format!("it is the input {}; give another --out", input.display())));
        }
        // Every file a command writes into a directory could be an input
        // of it there: no input may lie inside an output directory.
        if dir && std::fs::canonicalize(input).is_ok_and(|i| i.starts_with(&out_abs)) {
            return Err(err(format!(
                "the input {} lies inside it, where this command writes; give another --out",
                input.display()
            )));
        }
    }
    if !dir && out.is_dir() {
        return Err(err("it is a directory; --out names the file to write".into()));
    }
    let folder = if dir { out } else { parent_dir(out) };
    create_dir(folder)?;
    if !dir {
        write_target(out).map_err(|e| err(e.to_string()))?;
    }
    let probe = folder.join(format!(".touchdown-probe.{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|source| FileError::Io {
        path: folder.display().to_string(),
        action: "cannot write into",
        cause: source,
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// `p` made absolute with every part that exists resolved (links
/// followed): the place it names, whether or not it exists yet.
pub fn resolved(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
    };
    let mut head = abs.clone();
    let mut tail: Vec<std::ffi::OsString> = Vec::new();
    loop {
        if let Ok(c) = std::fs::canonicalize(&head) {
            return tail.iter().rev().fold(c, |acc, part| acc.join(part));
        }
        match (head.file_name().map(|n| n.to_os_string()), head.parent().map(Path::to_path_buf)) {
            (Some(name), Some(parent)) => {
                tail.push(name);
                head = parent;
            }
            _ => return abs,
        }
    }
}

/// Creates a directory and its parents (`cannot create` with the path).
pub fn create_dir(d: &Path) -> Result<(), FileError> {
    std::fs::create_dir_all(d).map_err(|cause| FileError::Io {
        path: d.display().to_string(),
        action: "cannot create",
        cause,
    })
}

/// The directory a file lives in (`.` for a bare name).
pub fn parent_dir(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// `target` written relative to the directory `base`, both made absolute
/// first (the current directory completes relative ones), so that a file
/// that names another stays valid wherever the pair is moved together.
pub fn relative_to(target: &Path, base: &Path) -> PathBuf {
    let absolute = |p: &Path| {
        let p = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
        };
        std::fs::canonicalize(&p).unwrap_or(p)
    };
    let (t, b) = (absolute(target), absolute(base));
    pathdiff::diff_paths(&t, &b).unwrap_or(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_canonical_form_ignores_key_order_and_the_digest_tells_documents_apart() {
        let a: serde_json::Value = serde_json::from_str(r#"{"b": 1, "a": {"y": [1, 2], "x": "s"}}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{"a": {"x": "s", "y": [1, 2]}, "b": 1}"#).unwrap();
        let c: serde_json::Value = serde_json::from_str(r#"{"a": {"x": "s", "y": [2, 1]}, "b": 1}"#).unwrap();
        assert_eq!(canonical_json(&a), r#"{"a":{"x":"s","y":[1,2]},"b":1}"#);
        assert_eq!(canonical_json(&a), canonical_json(&b));
        assert_ne!(digest(canonical_json(&a).as_bytes()), digest(canonical_json(&c).as_bytes()));
        // The published FNV-1a 64 test vectors.
        assert_eq!(digest(b""), "cbf29ce484222325");
        assert_eq!(digest(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn an_output_over_its_input_or_in_a_read_only_place_is_refused_before_any_work() {
        let tmp = std::env::temp_dir().join(format!("touchdown-out-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).unwrap();
        let input = tmp.join("p.json");
        std::fs::write(&input, "{}").unwrap();
        let e = check_output(&input, &[&input], false).unwrap_err().to_string();
        assert!(e.contains("it is the input"), "{e}");
        // The same file by another spelling.
        let e = check_output(&tmp.join(".").join("p.json"), &[&input], false).unwrap_err().to_string();
        assert!(e.contains("it is the input"), "{e}");
        let e = check_output(&tmp, &[&input], false).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        assert!(check_output(&tmp.join("new/r.json"), &[&input], false).is_ok());
        assert!(tmp.join("new").is_dir() && std::fs::read_dir(tmp.join("new")).unwrap().next().is_none());
        // A file where a directory must go.
        let e = check_output(&input.join("r.json"), &[], false).unwrap_err().to_string();
        assert!(e.contains("p.json"), "{e}");
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn relative_paths_climb_out_of_the_base() {
        let tmp = std::env::temp_dir().join(format!("touchdown-rel-{}", std::process::id()));
        std::fs::create_dir_all(tmp.join("a/b")).unwrap();
        std::fs::create_dir_all(tmp.join("c")).unwrap();
        std::fs::write(tmp.join("c/x.json"), "{}").unwrap();
        assert_eq!(relative_to(&tmp.join("c/x.json"), &tmp.join("a/b")), Path::new("../../c/x.json"));
        assert_eq!(relative_to(&tmp.join("c/x.json"), &tmp.join("c")), Path::new("x.json"));
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn a_file_of_another_kind_is_named_by_its_schema() {
        let tmp = std::env::temp_dir().join(format!("touchdown-schema-{}.json", std::process::id()));
        std::fs::write(&tmp, r#"{"schema": "touchdown.problem/1", "mode": "descent"}"#).unwrap();
        let e = read_schema::<serde_json::Value>(&tmp, "touchdown.results/1").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("$.schema") && msg.contains("touchdown.problem/1"), "{msg}");
        std::fs::write(&tmp, "[1, 2]").unwrap();
        let msg = read_schema::<serde_json::Value>(&tmp, "touchdown.results/1").unwrap_err().to_string();
        assert!(msg.contains("found none"), "{msg}");
        std::fs::remove_file(&tmp).unwrap();
    }
}
