//! Writing results: atomically, so that a reader never sees half a file.

use std::io::Write;
use std::path::Path;

use crate::{Error, Result};

/// Writes `value` as pretty JSON to `dir/name`, creating `dir` if missing.
///
/// Atomic: the text goes to a temporary file in the same directory, is
/// flushed to disk, then renamed over the target (rename is atomic within a
/// file system).
pub fn write_json_atomic(dir: &Path, name: &str, value: &impl serde::Serialize) -> Result<()> {
    let text =
        serde_json::to_string_pretty(value).map_err(|e| Error::Internal(e.to_string()))? + "\n";
    write_text_atomic(dir, name, &text)
}

/// Writes `text` to `dir/name` atomically (temporary file, flush, rename),
/// creating `dir` if missing.
pub fn write_text_atomic(dir: &Path, name: &str, text: &str) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let target = dir.join(name);
    let temp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut file = std::fs::File::create(&temp).map_err(io(&temp))?;
        file.write_all(text.as_bytes()).map_err(io(&temp))?;
        file.sync_all().map_err(io(&temp))?;
        std::fs::rename(&temp, &target).map_err(io(&target))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

#[cfg(test)]
mod tests {
    #[test]
    fn writes_into_a_new_directory_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a/b");
        super::write_json_atomic(&out, "s.json", &serde_json::json!({"x": 1})).unwrap();
        let text = std::fs::read_to_string(out.join("s.json")).unwrap();
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&text).unwrap()["x"],
            1
        );
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    }
}
