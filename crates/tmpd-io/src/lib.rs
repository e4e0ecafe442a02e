//! # tmpd-io — files for the front ends
//!
//! Scene and path input whose errors name the file, atomic output (temp file + rename), and the
//! append-only resume journal of long runs ([`Journal`]).

use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tmpd_geom::{Scene, Vec2, path_from_json_str};

/// Reads a scene file; errors name the file and the field.
pub fn read_scene(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read scene file {}", path.display()))?;
    Scene::from_json_str(&text).with_context(|| format!("invalid scene file {}", path.display()))
}

/// Reads a path file `{"points": [[x, y], ...]}`.
pub fn read_path(path: &Path) -> Result<Vec<Vec2>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read path file {}", path.display()))?;
    path_from_json_str(&text).with_context(|| format!("invalid path file {}", path.display()))
}

/// A temporary sibling of `path` that keeps its extension (so format detection still works).
pub fn temp_sibling(path: &Path) -> std::path::PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Writes `path` atomically: `write` fills a temporary sibling, which is then renamed over `path`,
/// so an interrupted run never leaves a half-written file.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_sibling(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes text atomically.
pub fn write_text_atomic(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |tmp| std::fs::write(tmp, text).map_err(Into::into))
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
    pub fn open(path: &Path, header: Option<&str>, mut keep: impl FnMut(&str) -> bool) -> Result<(Self, Vec<String>)> {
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
                        Some(_) => bail!(
                            "{} belongs to a run with other parameters; use another output or delete it",
                            path.display()
                        ),
                    }
                }
                lines.extend(all.filter(|l| keep(l)).map(String::from));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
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
            .with_context(|| format!("cannot open {} for appending", path.display()))?;
        Ok((Self { path: path.to_path_buf(), file: Mutex::new(file) }, lines))
    }

    /// [`Journal::open`] for JSON records; a complete line that does not parse is an error naming
    /// the file and the line (an interruption leaves only a torn last line, which is dropped).
    pub fn open_json<T: DeserializeOwned>(path: &Path, header: Option<&serde_json::Value>) -> Result<(Self, Vec<T>)> {
        let header = header.map(serde_json::to_string).transpose()?;
        let (journal, lines) = Self::open(path, header.as_deref(), |_| true)?;
        let first = 1 + usize::from(header.is_some());
        let records = lines
            .iter()
            .enumerate()
            .map(|(i, l)| serde_json::from_str(l).with_context(|| format!("{} line {}", path.display(), first + i)))
            .collect::<Result<_>>()?;
        Ok((journal, records))
    }

    /// Appends one line and flushes it to the file.
    pub fn append(&self, line: &str) -> Result<()> {
        let mut f =
            self.file.lock().map_err(|_| anyhow::anyhow!("a thread writing {} panicked", self.path.display()))?;
        // One write per line, so an interruption can only leave a torn last line.
        f.write_all(format!("{line}\n").as_bytes())
            .and_then(|()| f.flush())
            .with_context(|| format!("cannot append to {}", self.path.display()))
    }

    /// Appends one JSON record.
    pub fn append_json<T: Serialize>(&self, record: &T) -> Result<()> {
        self.append(&serde_json::to_string(record)?)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
