//! The run folder before a run: refused if it cannot be written or has too little room, the
//! outputs of an earlier run removed, its state kept to resume from (or removed with
//! `--fresh`), and the resolved configuration written.

use super::*;

/// Files of an earlier run in the same folder that this run rewrites. (Its recording
/// segments go too, unless this run resumes from its state: then it appends segments.)
const OUTPUTS: [&str; 4] = ["results", "latency", "logs", "summary.json"];

/// What the state files, logs, results and histograms of a run take at most, bytes.
const FOLDER_BYTES: u64 = 4 << 20;

/// Refuses a run folder that cannot take the run before anything starts: one that cannot be
/// written (a read-only filesystem, no permission), or whose filesystem has less free space
/// than the run will write (its recording's estimate for `run.steps` ticks, see
/// [`crate::record::size`], and [`FOLDER_BYTES`] for the rest).
pub(super) fn check_folder(out: &Path, cfg: &Config, record: bool) -> Result<(), String> {
    let unwritable = |e: std::io::Error| {
        format!("{}: the run folder cannot be written ({e}); choose another --out", out.display())
    };
    std::fs::create_dir_all(out).map_err(unwritable)?;
    storage::check_writable(out).map_err(unwritable)?;
    let recording = if record { crate::record::size::estimate(cfg) } else { 0 };
    let needed = recording + FOLDER_BYTES;
    match storage::free_bytes(out) {
        Some(free) if free < needed => Err(format!(
            "{}: {} free there, and this run needs about {} ({} for the recording of {} ticks, {} for \
             its state, logs and results); free some space, or choose another --out, fewer --steps or --no-record",
            out.display(),
            storage::format_bytes(free),
            storage::format_bytes(needed),
            storage::format_bytes(recording),
            cfg.run.steps,
            storage::format_bytes(FOLDER_BYTES),
        )),
        _ => Ok(()),
    }
}

pub(super) fn prepare_folder(out: &Path, cfg: &Config, fresh: bool) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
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
    std::fs::create_dir_all(out.join("logs")).map_err(|e| format!("{}: {e}", out.display()))?;
    let config = out.join("config.toml");
    storage::write_atomic(&config, cfg.to_toml().as_bytes()).map_err(|e| {
        match storage::no_space(&config, &e) {
            Some(full) => full.to_string(),
            None => format!("{}: {e}", config.display()),
        }
    })
}
