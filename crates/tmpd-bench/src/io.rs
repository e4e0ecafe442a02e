//! File input and atomic output.

use anyhow::{Context, Result};
use std::path::Path;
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
