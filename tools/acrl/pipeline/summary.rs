//! The run's `summary.json`, composed from what each role wrote into `results/`, and the
//! latency table printed at the end of a run.

use super::supervisor::Process;
use acrl_shared::Config;
use acrl_shared::latency::{LatencySummary, latency_table};
use acrl_shared::services::Role;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::Path;

/// Builds the summary of a finished (or interrupted) run.
pub fn compose(
    cfg: &Config,
    name: &str,
    dir: &Path,
    processes: &[Process],
    interrupted: bool,
) -> Result<Value, String> {
    let results: BTreeMap<Role, Value> =
        Role::ALL.into_iter().filter_map(|r| read_results(dir, r).map(|v| (r, v))).collect();
    // Interrupted before the arm started, a run did no step; otherwise the arm always reports.
    let steps = match results.get(&Role::Arm) {
        Some(arm) => arm.get("ticks").cloned().unwrap_or(Value::Null),
        None if interrupted => json!(0),
        None => {
            return Err(format!(
                "{}: the arm wrote no results (see logs/arm.log)",
                dir.join("results").display()
            ));
        }
    };
    let get =
        |role: Role, key: &str| results.get(&role).and_then(|v| v.get(key)).cloned().unwrap_or(Value::Null);
    let mut latency = serde_json::Map::new();
    for v in results.values() {
        if let Some(Value::Object(hists)) = v.get("latency_ns") {
            for (k, h) in hists {
                latency.insert(k.clone(), h.clone());
            }
        }
    }
    let procs: Vec<Value> = processes
        .iter()
        .map(|p| json!({ "role": p.role.name(), "pid": p.pid, "restarts": p.restarts, "generations": p.generations }))
        .collect();
    let recording = get(Role::Record, "recording");
    let (devices, device_fault, device_lost_at_tick) = devices(cfg, &results);
    Ok(json!({
        "run": name,
        "mode": cfg.run.mode.name(),
        "steps": steps,
        "seed": cfg.run.seed,
        "reward": cfg.run.reward.name(),
        "human": cfg.run.human.name(),
        "mae_all": get(Role::Arm, "mae_all"),
        "mae_last10k": get(Role::Arm, "mae_last10k"),
        "mae_last5k": get(Role::Arm, "mae_last5k"),
        "learner_digest": get(Role::Learner, "learner_digest"),
        "steps_per_second": get(Role::Arm, "steps_per_second"),
        "deadline_ns": get(Role::Arm, "deadline_ns"),
        "deadline_misses": get(Role::Arm, "deadline_misses"),
        "latency_ns": Value::Object(latency),
        "processes": procs,
        // What each role's last process obtained of its `[realtime]` settings.
        "realtime": results
            .iter()
            .filter_map(|(role, r)| Some((role.name().to_string(), r.get("realtime")?.clone())))
            .collect::<serde_json::Map<_, _>>(),
        "recording": recording,
        "devices": devices,
        "device_fault": device_fault,
        "device_lost_at_tick": device_lost_at_tick,
        "interrupted": interrupted,
    }))
}

/// The backends of the run and what their roles said of them: `devices` (`arm`, `emg`, and
/// `servo`, `myo` or `replay` as used), the fault of every device that was lost (each message
/// names its device; several are joined by `; `) and the earliest tick one was lost at.
fn devices(cfg: &Config, results: &BTreeMap<Role, Value>) -> (Value, Value, Value) {
    let mut devices = json!({ "arm": cfg.devices.arm.to_string(), "emg": cfg.devices.emg.to_string() });
    let mut faults = Vec::new();
    let mut lost_at: Option<u64> = None;
    for (role, keys) in [(Role::Arm, &["servo"][..]), (Role::Emg, &["myo", "replay"][..])] {
        let Some(r) = results.get(&role) else { continue };
        for key in keys {
            if let Some(v) = r.get(*key) {
                devices[*key] = v.clone();
            }
        }
        if let Some(fault) = r.get("device_fault").and_then(Value::as_str) {
            faults.push(fault.to_string());
            let tick = r.get("device_lost_at_tick").and_then(Value::as_u64);
            lost_at = match (lost_at, tick) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
        }
    }
    let fault = if faults.is_empty() { Value::Null } else { faults.join("; ").into() };
    (devices, fault, lost_at.map_or(Value::Null, Value::from))
}

/// The latency table of a summary: sense-to-act first (with the deadline misses), then every
/// hop.
pub fn table(summary: &Value) -> String {
    let Some(Value::Object(latency)) = summary.get("latency_ns") else {
        return String::new();
    };
    let parse = |v: &Value| serde_json::from_value::<LatencySummary>(v.clone()).ok();
    let misses = summary.get("deadline_misses").and_then(Value::as_u64);
    let mut rows: Vec<(&str, LatencySummary, Option<u64>)> = Vec::new();
    if let Some(s) = latency.get("sense_to_act").and_then(parse) {
        rows.push(("sense_to_act", s, misses));
    }
    for (name, v) in latency {
        if name != "sense_to_act"
            && let Some(s) = parse(v)
        {
            rows.push((name.as_str(), s, None));
        }
    }
    latency_table(&rows)
}

/// Reads a role's results file.
fn read_results(dir: &Path, role: Role) -> Option<Value> {
    let text = std::fs::read_to_string(super::results::results_path(dir, role.name())).ok()?;
    serde_json::from_str(&text).ok()
}
