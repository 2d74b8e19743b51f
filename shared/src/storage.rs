//! Files that survive faults: a results file is written whole or not at all, a file that is
//! memory-mapped is allocated in full when it is made (so a full disk is an error at its
//! creation, never a SIGBUS later), and a write that fails for lack of space is told apart from
//! other failures, with the free space left, so that a run stops with one clear message.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The exit status of a role process that stopped because its disk is full (the number of
/// `ENOSPC`): the supervisor stops the run instead of restarting the role.
pub const NO_SPACE_EXIT: u8 = 28;

/// A write that failed for lack of space, naming the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NoSpace {
    /// The file that could not be written.
    pub path: PathBuf,
    /// The space left on its filesystem for an unprivileged writer, bytes, where known.
    pub free_bytes: Option<u64>,
}

impl NoSpace {
    /// The failure of a write to `path`, with the free space there now.
    pub fn at(path: &Path) -> Self {
        Self { path: path.to_path_buf(), free_bytes: free_bytes(path) }
    }
}

impl std::fmt::Display for NoSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let free = self.free_bytes.map_or("unknown".to_string(), format_bytes);
        write!(f, "{}: no space left on device ({free} free there)", self.path.display())
    }
}

impl std::error::Error for NoSpace {}

/// Whether `e` says the filesystem (or the user's quota on it) is full.
pub fn is_no_space(e: &io::Error) -> bool {
    matches!(e.raw_os_error(), Some(code) if code == rustix::io::Errno::NOSPC.raw_os_error()
        || code == rustix::io::Errno::DQUOT.raw_os_error())
}

/// `Some` if the failed write of `path` with `e` was for lack of space.
pub fn no_space(path: &Path, e: &io::Error) -> Option<NoSpace> {
    is_no_space(e).then(|| NoSpace::at(path))
}

/// The space left to an unprivileged writer on the filesystem that holds `path` (or, if it
/// does not exist yet, its nearest existing parent), bytes.
pub fn free_bytes(path: &Path) -> Option<u64> {
    let mut at = Some(path);
    while let Some(p) = at {
        if let Ok(s) = rustix::fs::statvfs(p) {
            return Some(s.f_bavail.saturating_mul(s.f_frsize));
        }
        at = p.parent().filter(|d| !d.as_os_str().is_empty());
    }
    None
}

/// `n` bytes as a person reads them: `512 B`, `12.0 KiB`, `3.4 MiB`, `1.2 GiB`.
pub fn format_bytes(n: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if n < 1024 {
        return format!("{n} B");
    }
    let mut v = n as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// The folder of `path` (`.` for a bare file name).
fn folder(path: &Path) -> &Path {
    path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// The temporary file [`write_atomic`] writes `path` through: hidden, in the same folder (a
/// rename is atomic only within one filesystem), named by the process so writers never share it.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    folder(path).join(format!(".{name}.{}.tmp", std::process::id()))
}

/// Whether `name` is a file name [`temp_path`] gives: what a writer killed before its rename
/// left behind.
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Syncs a folder, so that a rename or a new file in it survives a power cut.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Writes `bytes` to `path` so that a reader sees the old file or the new one, never a part of
/// either: into [`temp_path`], synced, renamed over `path`, then the folder synced. On an error
/// the temporary file is removed and `path` is as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let temp = temp_path(path);
    let written = (|| {
        let mut file = OpenOptions::new().write(true).create(true).truncate(true).open(&temp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&temp, path)?;
        sync_dir(folder(path))
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    written
}

/// Allocates the first `len` bytes of `file` on its filesystem (`posix_fallocate`), so that
/// writing them later, through a memory map too, can no longer fail for lack of space. A
/// filesystem without `fallocate` gets them written as zeros.
pub fn allocate(file: &File, len: u64) -> io::Result<()> {
    match rustix::fs::fallocate(file, rustix::fs::FallocateFlags::empty(), 0, len) {
        Ok(()) => Ok(()),
        Err(e) if e == rustix::io::Errno::OPNOTSUPP => {
            file.set_len(len)?;
            let zeros = vec![0u8; 64 * 1024];
            let mut done = 0u64;
            while done < len {
                let n = zeros.len().min((len - done) as usize);
                rustix::io::pwrite(file, &zeros[..n], done)?;
                done += n as u64;
            }
            file.sync_data()
        }
        Err(e) => Err(e.into()),
    }
}

/// Checks that `dir` takes new files, by making and removing one: a read-only filesystem or a
/// folder without write permission is found before anything is started in it.
pub fn check_writable(dir: &Path) -> io::Result<()> {
    let probe = temp_path(&dir.join("write-check"));
    File::create(&probe)?;
    std::fs::remove_file(&probe)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("acrl-storage-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole_and_leaves_no_temporary_file() {
        let d = dir("atomic");
        let path = d.join("summary.json");
        std::fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new and longer").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new and longer");
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into())
            .collect();
        assert_eq!(names, ["summary.json"]);
        // A write that cannot rename (the target is a folder) leaves the old content alone.
        let blocked = d.join("taken");
        std::fs::create_dir(&blocked).unwrap();
        std::fs::write(blocked.join("inside"), "x").unwrap();
        assert!(write_atomic(&blocked, b"y").is_err());
        assert!(!temp_path(&blocked).exists(), "the temporary file is removed");
        assert!(is_temp_name(&temp_path(&path).file_name().unwrap().to_string_lossy()));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_allocated_in_full_takes_its_blocks_at_once() {
        use std::os::unix::fs::MetadataExt;
        let d = dir("allocate");
        let path = d.join("state");
        let file = OpenOptions::new().read(true).write(true).create(true).truncate(true).open(&path).unwrap();
        allocate(&file, 256 * 1024).unwrap();
        let m = std::fs::metadata(&path).unwrap();
        assert_eq!(m.len(), 256 * 1024);
        assert!(m.blocks() * 512 >= 256 * 1024, "{} blocks: still sparse", m.blocks());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn sizes_read_as_people_read_them_and_no_space_is_told_apart() {
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(12 * 1024), "12.0 KiB");
        assert_eq!(format_bytes(3 * 1024 * 1024 + 400 * 1024), "3.4 MiB");
        let full = io::Error::from_raw_os_error(rustix::io::Errno::NOSPC.raw_os_error());
        let denied = io::Error::from_raw_os_error(rustix::io::Errno::ACCESS.raw_os_error());
        assert!(is_no_space(&full) && !is_no_space(&denied));
        let e = no_space(Path::new("/"), &full).unwrap();
        assert!(e.to_string().starts_with("/: no space left on device ("), "{e}");
        assert!(free_bytes(Path::new("/no/such/folder/below/root")).is_some(), "the nearest parent's");
    }
}
