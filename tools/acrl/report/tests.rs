//! `acrl report` on small run folders the tests build themselves: histograms written with
//! [`LatencyHistogram`], a recording written with [`Recording`], no processes.

use super::*;
use crate::pipeline::summary::{DevicesSummary, RunSummary, SUMMARY_SCHEMA};
use crate::record::Recording;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Action, JointState, Reward, slots};

/// A temporary folder, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("acrl-report-{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const TICKS: u64 = 300;
const T0: u64 = 1_000_000_000;
const PERIOD: u64 = 30_303_030;

/// Writes latency histograms, summary.json and config.toml of a realtime run into `dir`.
fn write_latency(dir: &Path) {
    let mut s2a = LatencyHistogram::new("sense_to_act");
    let mut hop = LatencyHistogram::new("features-learner");
    for k in 0..TICKS {
        s2a.record(100_000 + k * 997 % 50_000);
        hop.record(20_000 + k * 331 % 9_000);
    }
    s2a.record(35_000_000);
    for h in [&s2a, &hop] {
        h.write_hgrm(&dir.join("latency").join(format!("{}.hgrm", h.name()))).unwrap();
    }
    let cfg = Config::load(None, &["run.mode=\"realtime\"".into()]).unwrap();
    let summary = RunSummary {
        schema_version: SUMMARY_SCHEMA,
        run: "report-test".into(),
        mode: Mode::Realtime,
        steps: TICKS,
        seed: cfg.run.seed,
        reward: cfg.run.reward,
        human: cfg.run.human,
        mae_all: None,
        mae_last10k: None,
        mae_last5k: None,
        joints: Vec::new(),
        learner_digest: None,
        steps_per_second: None,
        deadline_ns: Some(30_000_000),
        deadline_misses: Some(1),
        latency_ns: [&s2a, &hop].map(|h| (h.name().to_string(), h.summary())).into(),
        processes: Vec::new(),
        realtime: BTreeMap::new(),
        recording: None,
        devices: DevicesSummary {
            arm: cfg.devices.arm.to_string(),
            emg: cfg.devices.emg.to_string(),
            servo: None,
            nao: None,
            ros2: None,
            myo: None,
            replay: None,
            remote_emg: None,
        },
        device_fault: None,
        device_lost_at_tick: None,
        interrupted: false,
    };
    std::fs::write(dir.join("summary.json"), serde_json::to_string(&summary).unwrap()).unwrap();
    std::fs::write(dir.join("config.toml"), cfg.to_toml()).unwrap();
}

/// Writes a recording of TICKS ticks, with tick 7's action missing (a deadline miss).
fn write_recording(dir: &Path) {
    let cfg = Config::paper();
    let mut rec = Recording::create(&dir.join("recording.mcap"), &cfg.to_toml(), &BTreeMap::new()).unwrap();
    let js = rec.add_topic::<JointState>("joint_state").unwrap();
    let act = rec.add_topic::<Action>("action").unwrap();
    let rew = rec.add_topic::<Reward>("reward").unwrap();
    for k in 0..TICKS {
        let t = T0 + k * PERIOD + (k % 5) * 40_000;
        let theta = 0.5 + 0.3 * (k as f64 / 50.0).sin();
        let header = Header::new(k, t, t + 5_000);
        let state = JointState {
            header,
            theta: slots(&[theta]),
            target: slots(&[0.8]),
            joints: 1,
            ..Default::default()
        };
        rec.write(js, &state, t + 6_000).unwrap();
        let header = Header::new(k, t, t + 20_000);
        let total = slots(&[if k % 3 == 0 { 1.0 } else { -0.5 }]);
        let reward = Reward { header, total, joints: 1, ..Default::default() };
        rec.write(rew, &reward, t + 21_000).unwrap();
        if k != 7 {
            let header = Header::new(k, t, t + 90_000 + k * 100);
            let a = Action {
                header,
                a: slots(&[0.01]),
                mu: slots(&[k as f64 * 1e-3]),
                sigma: slots(&[1.0 - k as f64 * 1e-3]),
                joints: 1,
                ..Default::default()
            };
            rec.write(act, &a, t + 95_000).unwrap();
        }
    }
    let end = Header::new(TICKS, T0 + TICKS * PERIOD, T0 + TICKS * PERIOD).with_flags(Header::END);
    rec.write(js, &JointState { header: end, ..Default::default() }, T0 + TICKS * PERIOD).unwrap();
    rec.finish().unwrap();
}

/// The width and height of a PNG file, checking its signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    assert_eq!(&bytes[12..16], b"IHDR", "{}", path.display());
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert!(bytes.len() > 5_000, "{} is only {} bytes", path.display(), bytes.len());
    (be(16), be(20))
}

#[test]
fn a_full_run_folder_gets_every_figure() {
    let dir = TempDir::new("full");
    write_latency(&dir.0);
    write_recording(&dir.0);
    let written = run(&dir.0).unwrap();
    let names: Vec<_> =
        written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["latency_distribution.png", "latency_timeseries.png", "learning.png"]);
    for p in &written {
        assert!(p.starts_with(dir.0.join("report")), "{}", p.display());
        let (w, h) = png_size(p);
        assert!(w >= 1000 && h >= 700, "{}: {w}x{h}", p.display());
    }
}

#[test]
fn ticks_are_joined_by_sequence() {
    let dir = TempDir::new("ticks");
    write_recording(&dir.0);
    let ticks = read_ticks(&[dir.0.join("recording.mcap")]).unwrap();
    assert_eq!(ticks.len(), TICKS as usize, "the end mark is left out");
    assert!(ticks[7].action.is_none());
    let t3 = ticks[3];
    assert_eq!((t3.seq, t3.t_sense_ns), (3, T0 + 3 * PERIOD + 3 * 40_000));
    assert_eq!(t3.action.unwrap().0 - t3.t_sense_ns, 90_300);
    assert_eq!(t3.reward, Some(1.0));
    let fig = learning(&ticks);
    // The missed tick keeps the last mu and acts 0.
    assert_eq!((fig[7].a[0], fig[7].mu), (0.0, fig[6].mu));
    let panels = timeseries_panels(&ticks, Some(Mode::Realtime), 1e9 / PERIOD as f64, &[]);
    assert_eq!(panels[0].points.len(), TICKS as usize - 1);
    // Ticks start up to 160 us late in this recording, the most punctual at 0.
    let lateness: Vec<f64> = panels[1].points.iter().map(|p| p.1).collect();
    assert!(lateness.iter().all(|&l| (-0.01..160.01).contains(&l)), "{lateness:?}");
}

#[test]
fn a_folder_without_a_recording_gets_the_latency_plot() {
    let dir = TempDir::new("norec");
    write_latency(&dir.0);
    let written = run(&dir.0).unwrap();
    assert_eq!(written, [dir.0.join("report").join("latency_distribution.png")]);
    png_size(&written[0]);
}

#[test]
fn errors_name_the_file_at_fault() {
    let dir = TempDir::new("bad");
    let e = run(&dir.0.join("nosuch")).unwrap_err().to_string();
    assert!(e.ends_with("nosuch: no such run folder"), "{e}");
    let e = run(&dir.0).unwrap_err().to_string();
    assert!(e.contains("nothing to report"), "{e}");

    write_latency(&dir.0);
    let bad = dir.0.join("latency").join("broken.hgrm");
    std::fs::write(&bad, "Value Percentile TotalCount 1/(1-Percentile)\n\n1.0 oops 1 1.0\n").unwrap();
    let e = run(&dir.0).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: line 3", bad.display())), "{e}");
    std::fs::remove_file(&bad).unwrap();

    let summary = std::fs::read_to_string(dir.0.join("summary.json")).unwrap();
    std::fs::write(dir.0.join("summary.json"), "{ not json").unwrap();
    let e = run(&dir.0).unwrap_err().to_string();
    assert!(e.contains("summary.json"), "{e}");
    let other = summary.replacen(&format!("\"schema_version\":{SUMMARY_SCHEMA}"), "\"schema_version\":99", 1);
    std::fs::write(dir.0.join("summary.json"), other).unwrap();
    let e = run(&dir.0).unwrap_err().to_string();
    assert!(e.contains("summary.json") && e.contains("schema version 99"), "{e}");
    std::fs::remove_file(dir.0.join("summary.json")).unwrap();

    std::fs::write(dir.0.join("recording.mcap"), b"not an mcap file").unwrap();
    let e = run(&dir.0).unwrap_err().to_string();
    assert!(e.contains("recording.mcap"), "{e}");
}
