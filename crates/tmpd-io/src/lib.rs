//! # tmpd-io — files for the front ends
//!
//! Scene and path input whose errors name the file, atomic output (temp file + rename), and the
//! append-only resume journal of long runs ([`Journal`]).

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tmpd_geom::{GeomError, Scene, Vec2, path_from_json_str};

/// What went wrong with a file; every variant names it.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// It could not be read.
    #[error("cannot read {kind} {}", path.display())]
    Read {
        /// What the file holds ("scene file", "path file", ...).
        kind: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's account.
        source: std::io::Error,
    },
    /// It could not be written, moved into place or appended to.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's account.
        source: std::io::Error,
    },
    /// A scene or path file is not valid (the source names the field).
    #[error("invalid {kind} {}", path.display())]
    Invalid {
        /// What the file holds.
        kind: &'static str,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        source: GeomError,
    },
    /// A journal line is not a valid record.
    #[error("{} line {line} is not a valid record", path.display())]
    Record {
        /// The journal.
        path: PathBuf,
        /// Its line number, from 1.
        line: usize,
        /// serde's account.
        source: serde_json::Error,
    },
    /// A record could not be serialized.
    #[error("cannot serialize a record for {}", path.display())]
    Serialize {
        /// The journal.
        path: PathBuf,
        /// serde's account.
        source: serde_json::Error,
    },
    /// A journal belongs to a run with other parameters.
    #[error("{} belongs to a run with other parameters; use another output or delete it", path.display())]
    OtherRun {
        /// The journal.
        path: PathBuf,
    },
}

/// Reads a text file; `kind` names what it holds in the error.
pub fn read_text(kind: &'static str, path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Read { kind, path: path.into(), source })
}

/// Reads a model's files: `file` (`model.safetensors`) and the `model.json` beside it.
pub fn read_model_files(file: &Path) -> Result<(Vec<u8>, String), IoError> {
    let weights =
        std::fs::read(file).map_err(|source| IoError::Read { kind: "model file", path: file.into(), source })?;
    Ok((weights, read_text("model config", &file.with_extension("json"))?))
}

/// Reads a scene file; errors name the file and the field.
pub fn read_scene(path: &Path) -> Result<Scene, IoError> {
    let kind = "scene file";
    Scene::from_json_str(&read_text(kind, path)?).map_err(|source| IoError::Invalid { kind, path: path.into(), source })
}

/// Reads a path file `{"points": [[x, y], ...]}`.
pub fn read_path(path: &Path) -> Result<Vec<Vec2>, IoError> {
    let kind = "path file";
    path_from_json_str(&read_text(kind, path)?).map_err(|source| IoError::Invalid { kind, path: path.into(), source })
}

/// A temporary sibling of `path` that keeps its extension (so format detection still works).
pub fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Writes `path` atomically: `write` fills a temporary sibling, which is then renamed over `path`,
/// so an interrupted run never leaves a half-written file.
pub fn write_atomic<E: From<IoError>>(path: &Path, write: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E> {
    let tmp = temp_sibling(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|source| IoError::Write { path: path.into(), source }.into())
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |tmp| std::fs::write(tmp, bytes).map_err(|source| IoError::Write { path: path.into(), source }))
}

/// Writes text atomically.
pub fn write_text_atomic(path: &Path, text: &str) -> Result<(), IoError> {
    write_bytes_atomic(path, text.as_bytes())
}

/// An append-only file of finished work, one line per record, that a rerun of an interrupted job
/// resumes from: `trials.jsonl` of a benchmark, the context journal of `tmpd data`, the training
/// log. An optional header line names the run, so that a journal of another run is refused rather
/// than mixed in. A last line cut short by an interruption is dropped.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Journal {
    /// Opens (or creates) the journal at `path` and returns it with the lines already in it (the
    /// header excluded), keeping those `keep` accepts. The file is rewritten atomically without a
    /// torn last line or the lines `keep` refused, then opened for appending.
    pub fn open(
        path: &Path,
        header: Option<&str>,
        mut keep: impl FnMut(&str) -> bool,
    ) -> Result<(Self, Vec<String>), IoError> {
        let mut lines = Vec::new();
        match std::fs::read_to_string(path) {
            Ok(text) => {
                let complete = text.ends_with('\n');
                let mut all: Vec<&str> = text.lines().collect();
                if !complete && all.pop().is_some() {
                    eprintln!("dropping the unfinished last line of {}", path.display());
                }
                let mut all = all.into_iter();
                if let Some(h) = header {
                    match all.next() {
                        Some(first) if first == h => {}
                        None => {}
                        Some(_) => return Err(IoError::OtherRun { path: path.into() }),
                    }
                }
                lines.extend(all.filter(|l| keep(l)).map(String::from));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(IoError::Read { kind: "journal", path: path.into(), source }),
        }
        let mut text: String = header.map(|h| format!("{h}\n")).unwrap_or_default();
        for l in &lines {
            text += l;
            text.push('\n');
        }
        write_text_atomic(path, &text)?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|source| IoError::Write { path: path.into(), source })?;
        Ok((Self { path: path.to_path_buf(), file: Mutex::new(file) }, lines))
    }

    /// [`Journal::open`] for JSON records; a complete line that does not parse is an error naming
    /// the file and the line (an interruption leaves only a torn last line, which is dropped).
    pub fn open_json<T: DeserializeOwned>(
        path: &Path,
        header: Option<&serde_json::Value>,
    ) -> Result<(Self, Vec<T>), IoError> {
        let header = header.map(|h| h.to_string());
        let (journal, lines) = Self::open(path, header.as_deref(), |_| true)?;
        let first = 1 + usize::from(header.is_some());
        let records = lines
            .iter()
            .enumerate()
            .map(|(i, l)| {
                serde_json::from_str(l).map_err(|source| IoError::Record { path: path.into(), line: first + i, source })
            })
            .collect::<Result<_, _>>()?;
        Ok((journal, records))
    }

    /// Appends one line and flushes it to the file.
    pub fn append(&self, line: &str) -> Result<(), IoError> {
        // A thread that panicked while holding the lock left at most a torn line behind.
        let mut f = self.file.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        // One write per line, so an interruption can only leave a torn last line.
        f.write_all(format!("{line}\n").as_bytes())
            .and_then(|()| f.flush())
            .map_err(|source| IoError::Write { path: self.path.clone(), source })
    }

    /// Appends one JSON record.
    pub fn append_json<T: Serialize>(&self, record: &T) -> Result<(), IoError> {
        let line =
            serde_json::to_string(record).map_err(|source| IoError::Serialize { path: self.path.clone(), source })?;
        self.append(&line)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
