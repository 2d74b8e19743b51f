//! Follows the roles' log files (`logs/<role>.log`) from where it last stopped, line by line, so
//! the recorder can copy each line into the recording as it is written. Only complete lines are
//! handed on; a line still being written waits for its end. The offsets it has reached are
//! state: a restarted recorder goes on from them instead of copying every line again.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Reads at most this much of one file per poll, so one chatty role cannot stall the recorder.
const MOST_PER_POLL: u64 = 1 << 20;

/// The log files of a run folder being followed.
pub struct LogTail {
    dir: PathBuf,
    /// Per log name (the file's stem, the role): the file once opened, and the offset of the
    /// first byte not yet handed on.
    files: BTreeMap<String, (Option<File>, u64)>,
    buf: Vec<u8>,
}

impl LogTail {
    /// Follows the `.log` files of `dir`, each from its offset in `offsets` (0 if none).
    pub fn new(dir: &Path, offsets: &BTreeMap<String, u64>) -> Self {
        let files = offsets.iter().map(|(name, &at)| (name.clone(), (None, at))).collect();
        Self { dir: dir.to_path_buf(), files, buf: Vec::new() }
    }

    /// Hands every complete line written since the last poll to `line(name, text)`, file by
    /// file (without the newline; invalid UTF-8 replaced). A file that cannot be read is
    /// skipped until the next poll.
    pub fn poll(&mut self, mut line: impl FnMut(&str, &str)) {
        if let Ok(entries) = std::fs::read_dir(&self.dir) {
            for entry in entries.flatten() {
                let path = entry.path();
                if path.extension().is_some_and(|e| e == "log")
                    && let Some(stem) = path.file_stem().and_then(|s| s.to_str())
                    && !self.files.contains_key(stem)
                {
                    self.files.insert(stem.to_string(), (None, 0));
                }
            }
        }
        for (name, (file, at)) in &mut self.files {
            if file.is_none() {
                *file = File::open(self.dir.join(format!("{name}.log"))).ok();
            }
            let Some(f) = file else { continue };
            self.buf.clear();
            if f.seek(SeekFrom::Start(*at)).is_err()
                || f.take(MOST_PER_POLL).read_to_end(&mut self.buf).is_err()
            {
                continue;
            }
            let Some(end) = self.buf.iter().rposition(|&b| b == b'\n') else { continue };
            for text in self.buf[..end].split(|&b| b == b'\n') {
                line(name, &String::from_utf8_lossy(text));
            }
            *at += end as u64 + 1;
        }
    }

    /// How far each file has been handed on.
    pub fn offsets(&self) -> BTreeMap<String, u64> {
        self.files.iter().map(|(name, (_, at))| (name.clone(), *at)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn lines(tail: &mut LogTail) -> Vec<String> {
        let mut got = Vec::new();
        tail.poll(|name, text| got.push(format!("{name}: {text}")));
        got
    }

    #[test]
    fn complete_lines_once_each_and_from_the_saved_offsets() {
        let dir = std::env::temp_dir().join(format!("acrl-logtail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut arm = File::create(dir.join("arm.log")).unwrap();
        std::fs::write(dir.join("notes.txt"), "not a log\n").unwrap();
        let mut tail = LogTail::new(&dir, &BTreeMap::new());
        assert!(lines(&mut tail).is_empty());
        write!(arm, "one\ntwo\nthr").unwrap();
        assert_eq!(lines(&mut tail), ["arm: one", "arm: two"]);
        writeln!(arm, "ee").unwrap();
        std::fs::write(dir.join("learner.log"), "a\n").unwrap();
        assert_eq!(lines(&mut tail), ["arm: three", "learner: a"]);
        assert!(lines(&mut tail).is_empty());
        // A restarted follower goes on where the first stopped.
        let saved = tail.offsets();
        writeln!(arm, "four").unwrap();
        let mut again = LogTail::new(&dir, &saved);
        assert_eq!(lines(&mut again), ["arm: four"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
