//! The table `acrl status` prints, of a run on this host and of one reached through its
//! bridge alike: a heading line, then a row per process.

/// One process of a run, as the table shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusRow<'a> {
    pub role: &'a str,
    /// None while the role is down (shown as `-`).
    pub pid: Option<u32>,
    pub generation: u32,
    pub restarts: u32,
    pub state: &'a str,
    pub tick: u64,
}

/// The run's heading line, the column names and a line per row.
pub fn status_table<'a>(heading: &str, rows: impl IntoIterator<Item = StatusRow<'a>>) -> String {
    let mut s = format!(
        "{heading}\n{:<10} {:>8} {:>5} {:>9} {:<9} {:>8}\n",
        "role", "pid", "gen", "restarts", "state", "tick"
    );
    for r in rows {
        let pid = r.pid.map_or_else(|| "-".to_string(), |pid| pid.to_string());
        s += &format!(
            "{:<10} {pid:>8} {:>5} {:>9} {:<9} {:>8}\n",
            r.role, r.generation, r.restarts, r.state, r.tick
        );
    }
    s
}
