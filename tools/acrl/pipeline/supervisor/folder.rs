//! The run folder before a run: refused if it cannot be written or has too little room, the
//! outputs of an earlier run removed, its state kept to resume from (or removed with
//! `--fresh`), and the resolved configuration written.

use super::*;

/// Files of an earlier run in the same folder that this run rewrites. (Its recording
/// segments go too, unless this run resumes from its state: then it appends segments.)
const OUTPUTS: [&str; 4] = ["results", "latency", "logs", "summary.json"];

/// What the state files, logs, results and histograms of a run take at most, bytes.
const FOLDER_BYTES: u64 = 4 << 20;

/// Why a run folder cannot take the run; each names the folder or file.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A folder that cannot be written (a read-only filesystem, no permission).
    #[error("{}: the run folder cannot be written ({source}); choose another --out", path.display())]
    Unwritable {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A filesystem with less free space than the run will write.
    #[error(
        "{}: {} free there, and this run needs about {} ({} for the recording of {steps} ticks, {} for \
         its state, logs and results); free some space, or choose another --out, fewer --steps or --no-record",
        path.display(),
        storage::format_bytes(*free),
        storage::format_bytes(recording + FOLDER_BYTES),
        storage::format_bytes(*recording),
        storage::format_bytes(FOLDER_BYTES)
    )]
    TooLittleRoom {
        /// The folder.
        path: PathBuf,
        /// Its filesystem's free bytes.
        free: u64,
        /// The recording's estimate, bytes.
        recording: u64,
        /// The run's ticks.
        steps: u64,
    },
    /// A file or folder of the run that could not be made.
    #[error("{}: {what}{source}", path.display())]
    Make {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// The disk filled while the configuration was written.
    #[error(transparent)]
    NoSpace(#[from] storage::NoSpace),
}

/// Refuses a run folder that cannot take the run before anything starts: one that cannot be
/// written (a read-only filesystem, no permission), or whose filesystem has less free space
/// than the run will write (its recording's estimate for `run.steps` ticks, see
/// [`crate::record::size`], and [`FOLDER_BYTES`] for the rest).
pub(super) fn check_folder(out: &Path, cfg: &Config, record: bool) -> Result<(), FolderError> {
    let unwritable = |source: std::io::Error| FolderError::Unwritable { path: out.to_path_buf(), source };
    std::fs::create_dir_all(out).map_err(unwritable)?;
    storage::check_writable(out).map_err(unwritable)?;
    let recording = if record { crate::record::size::estimate(cfg) } else { 0 };
    match storage::free_bytes(out) {
        Some(free) if free < recording + FOLDER_BYTES => {
            Err(FolderError::TooLittleRoom { path: out.to_path_buf(), free, recording, steps: cfg.run.steps })
        }
        _ => Ok(()),
    }
}

pub(super) fn prepare_folder(out: &Path, cfg: &Config, fresh: bool) -> Result<(), FolderError> {
    let make = |path: &Path, what: &'static str| {
        let path = path.to_path_buf();
        move |source| FolderError::Make { path, what, source }
    };
    std::fs::create_dir_all(out).map_err(make(out, "cannot create: "))?;
    for old in OUTPUTS {
        let p = out.join(old);
        let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
    }
    // What writers killed before their rename left.
    for e in std::fs::read_dir(out).into_iter().flatten().flatten() {
        if storage::is_temp_name(&e.file_name().to_string_lossy()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let state = state_dir(out);
    if fresh {
        let _ = std::fs::remove_dir_all(&state);
    }
    let resuming = state.is_dir() && std::fs::read_dir(&state).is_ok_and(|mut d| d.next().is_some());
    if resuming {
        info!("resuming from the state files in {} (--fresh starts anew)", state.display());
    } else {
        // A run that starts anew records anew.
        for path in segment::segments(out) {
            let _ = std::fs::remove_file(path);
        }
    }
    std::fs::create_dir_all(out.join("logs")).map_err(make(out, ""))?;
    let config = out.join("config.toml");
    storage::write_atomic(&config, cfg.to_toml().as_bytes()).map_err(|e| {
        match storage::no_space(&config, &e) {
            Some(full) => FolderError::NoSpace(full),
            None => make(&config, "")(e),
        }
    })
}
