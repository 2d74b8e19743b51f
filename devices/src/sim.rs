//! `acrl sim-device`: a simulated device served on a pty (a Dynamixel chain, a Myo's dongle) or
//! as a NAOqi session (a Nao), for the tests and for trying a backend without its hardware.
//! Behind the `sim` feature: a run's roles never link it.

use crate::{nao, pty, seconds, sim_dongle, sim_servo};
use acrl_shared::Config;
use acrl_shared::devices::{ArmBackend, DeviceTextError};
use acrl_shared::joints::JointTable;
use std::path::Path;
use std::time::{Duration, Instant};

/// Serves a simulated Nao: a libqi session listening at `url` with an `ALMotion` whose left-arm
/// joints (all of [`acrl_shared::devices::NAO_LEFT_ARM`], within their ranges) move toward
/// their commanded angles at a bounded speed while they are stiff
/// (`python -m acrl_node.nao sim`, with `devices.nao.python`), replacing this process. The
/// joints a run of `cfg` on a Nao moves stand at their `theta_0` at power-up.
pub fn run_sim_nao(url: &str, log: Option<&Path>, cfg: &Config) -> Result<(), SimDeviceError> {
    use std::os::unix::process::CommandExt;
    ArmBackend::naoqi_address(url).map_err(SimDeviceError::NaoUrl)?;
    let mut on_nao = cfg.clone();
    on_nao.devices.arm = ArmBackend::Nao { url: url.to_string() };
    let joints = nao::sim_joints_arg(&on_nao.joints());
    let python = &cfg.devices.nao.python;
    let mut cmd = std::process::Command::new(python);
    cmd.args(["-m", "acrl_node.nao", "sim", "--url", url, "--joints", &joints]);
    if let Some(log) = log {
        cmd.arg("--log").arg(log);
    }
    let source = cmd.exec();
    Err(SimDeviceError::NaoPython { python: python.clone(), source })
}

/// Why `acrl sim-device` cannot serve the device asked for.
#[derive(Debug, thiserror::Error)]
pub enum SimDeviceError {
    /// Options that do not go together or are out of range: what to change, in words.
    #[error("{0}")]
    Usage(String),
    /// The pty the device is served on.
    #[error(transparent)]
    Pty(#[from] pty::PtyError),
    /// The WaitSet that watches for termination signals.
    #[error("simulated device: {what}: {detail}")]
    Signals {
        /// What failed.
        what: &'static str,
        /// iceoryx2's reason.
        detail: String,
    },
    /// The thread serving the device panicked.
    #[error("simulated device: the serving thread panicked")]
    Panicked,
    /// A NAOqi URL that does not parse.
    #[error(transparent)]
    NaoUrl(DeviceTextError),
    /// The simulated Nao's Python could not be started.
    #[error("devices.nao.python = {python}: cannot start the simulated Nao: {source}")]
    NaoPython {
        /// The interpreter configured.
        python: String,
        /// Why it did not start.
        source: std::io::Error,
    },
}

/// What `acrl sim-device` simulates beyond its kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimDeviceOptions {
    /// The ids of a simulated Dynamixel chain; none: the servo ids of the configuration's joints.
    pub ids: Vec<u8>,
    /// The device vanishes after this many seconds, as an unplugged adapter does.
    pub unplug_after_s: Option<f64>,
    /// With `unplug_after_s`, only the servo of this id vanishes, the rest of the chain stays.
    pub unplug_id: Option<u8>,
}

/// The simulated chain `options` ask for: the servos of their ids (or of the joints of `cfg`),
/// and when to unplug which.
fn sim_chain(options: &SimDeviceOptions, cfg: &Config) -> Result<sim_servo::SimBusOptions, SimDeviceError> {
    let usage = |problem: String| Err(SimDeviceError::Usage(problem));
    let ids = if options.ids.is_empty() {
        cfg.joints().iter().map(|j| j.servo.id).collect()
    } else {
        options.ids.clone()
    };
    if let Some(id) = ids.iter().find(|&&id| !acrl_shared::devices::DYNAMIXEL_IDS.contains(&id)) {
        return usage(format!("--ids: {id} is not a servo id (0..=252)"));
    }
    if let Some((_, id)) = ids.iter().enumerate().find(|(i, id)| ids[..*i].contains(id)) {
        return usage(format!("--ids: {id} is given twice"));
    }
    let mut chain = sim_servo::SimBusOptions::chain(&ids, sim_servo::SimServoOptions::default());
    if let Some(id) = options.unplug_id {
        let Some(after) = options.unplug_after_s else {
            return usage(format!("--unplug-id {id} needs --unplug-after SECONDS"));
        };
        if !ids.contains(&id) {
            return usage(format!("--unplug-id {id}: no servo of the chain has that id"));
        }
        chain.unplug = Some((id, seconds(after)));
    }
    Ok(chain)
}

/// Serves a simulated device on a pty linked at `link` until the process is asked to stop
/// (SIGINT, SIGTERM) or, with `unplug_after_s`, until it unplugs itself: `dynamixel`, a chain
/// of XM430-W350s with the ids of `options` (or of the joints of `cfg`), answering Sync Read and
/// Sync Write; `myo`, a BLED112 with a Myo in range streaming the simulated person of `cfg`, a
/// channel group for each joint. The link goes with the device. It prints the link and the pty
/// it serves when it starts and, at the end, the device's final state as `key=value` pairs: the
/// sync instructions the bus received, then each servo's position, goal, torque, reads of
/// Present Position and the goals it took; the dongle's notifications.
pub fn run_sim_device(kind: &str, link: &Path, options: &SimDeviceOptions) -> Result<(), SimDeviceError> {
    run_sim_device_with(kind, link, options, &Config::paper())
}

/// [`run_sim_device`] with the joints and the simulated person (EMG parameters, targets, seed)
/// of `cfg`.
pub fn run_sim_device_with(
    kind: &str,
    link: &Path,
    options: &SimDeviceOptions,
    cfg: &Config,
) -> Result<(), SimDeviceError> {
    use iceoryx2::prelude::*;
    use iceoryx2::waitset::{WaitSetRunError, WaitSetRunResult};
    let unplug_after_s = options.unplug_after_s;
    if let Some(s) = unplug_after_s
        && !(s.is_finite() && s >= 0.0)
    {
        return Err(SimDeviceError::Usage(format!("--unplug-after {s}: must be a number of seconds >= 0")));
    }
    if !matches!(kind, "dynamixel" | "myo") {
        return Err(SimDeviceError::Usage(format!(
            "`{kind}` is not a simulated device on a pty: expected dynamixel or myo"
        )));
    }
    let chain = if kind == "dynamixel" { Some(sim_chain(options, cfg)?) } else { None };
    if chain.is_none() && (!options.ids.is_empty() || options.unplug_id.is_some()) {
        return Err(SimDeviceError::Usage(format!(
            "--ids and --unplug-id are for a dynamixel chain, not `{kind}`"
        )));
    }
    let what = match &chain {
        Some(c) if c.servos.len() == 1 => format!("Dynamixel XM430-W350 (id {}, any baud)", c.servos[0].id),
        Some(c) => {
            let ids: Vec<String> = c.servos.iter().map(|s| s.id.to_string()).collect();
            format!("chain of {} Dynamixel XM430-W350s (ids {}, any baud)", ids.len(), ids.join(", "))
        }
        None => "BLED112 dongle with a Myo armband in range".to_string(),
    };
    // The WaitSet only listens for termination signals, waking every slice to look at the clock.
    // Its first run installs the signal handlers: before the link appears, so that whoever sees
    // the link may stop the device.
    const SLICE: Duration = Duration::from_millis(20);
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| SimDeviceError::Signals { what: "cannot create a WaitSet", detail: format!("{e:?}") })?;
    let stop = |r: &Result<WaitSetRunResult, WaitSetRunError>| {
        matches!(r, Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt))
    };
    let _tick = ws.attach_interval(SLICE).map_err(|e| SimDeviceError::Signals {
        what: "cannot attach an interval",
        detail: format!("{e:?}"),
    })?;
    let first = ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::ZERO);
    if stop(&first) {
        return Ok(());
    }
    let pty = pty::SimPty::create(link)?;
    println!("simulated {what} at {} -> {}", link.display(), pty.slave_path().display());
    let control = pty::SimControl::new();
    let c = control.clone();
    let serving = match chain {
        Some(chain) => std::thread::spawn(move || {
            sim_servo::serve_pty(pty, chain, &c).map(|r| {
                let b = &r.bus;
                let mut end = vec![format!("bus at the end: sync_writes={} sync_reads={}", b.sync_writes, b.sync_reads)];
                end.extend(b.servos().iter().map(|s| {
                    let torque = if s.torque() { "on" } else { "off" };
                    let answering = if s.answering() { "yes" } else { "no" };
                    let (lo, hi) = if s.goals == 0 {
                        ("-".to_string(), "-".to_string())
                    } else {
                        (s.goal_min.to_string(), s.goal_max.to_string())
                    };
                    format!(
                        "servo at the end: id={} position={} goal={} torque={torque} position_reads={} goals={} \
                         goal_min={lo} goal_max={hi} answering={answering}",
                        s.id(),
                        s.position(),
                        s.goal(),
                        s.position_reads,
                        s.goals
                    )
                }));
                (r.ending, end.join("\n"))
            })
        }),
        None => {
            let joints = cfg.joints();
            let mut options = sim_dongle::SimDongleOptions::paper();
            options.emg = cfg.emg.clone();
            options.groups = joints.channel_groups();
            options.targets = joints.trajectories();
            options.seed = acrl_shared::seeds::stream_seed(cfg.run.seed, acrl_shared::seeds::Stream::Emg);
            std::thread::spawn(move || {
                sim_dongle::serve_pty(pty, options, &c).map(|r| {
                    let d = &r.dongle;
                    let end = format!(
                        "dongle at the end: notifications={} dropped={} commands={}",
                        d.notifications, d.dropped, d.commands
                    );
                    (r.ending, end)
                })
            })
        }
    };
    // With an id to unplug, the chain pulls that servo's plug itself; the line stays.
    let unplug_after_s = unplug_after_s.filter(|_| options.unplug_id.is_none());
    let unplug_at = unplug_after_s.map(|s| Instant::now() + seconds(s));
    while !serving.is_finished() {
        let r = ws.wait_and_process_once(|_| CallbackProgression::Continue);
        if stop(&r) {
            control.stop();
        }
        if unplug_at.is_some_and(|t| Instant::now() >= t) {
            control.unplug();
        }
    }
    let (ending, end) = serving.join().map_err(|_| SimDeviceError::Panicked)??;
    if ending == pty::Ending::Unplugged {
        println!("unplugged {}", link.display());
    }
    println!("{end}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FaultKind, HOME_TOLERANCE, open_arm, preflight};

    #[test]
    fn a_simulated_device_unplugs_itself_on_schedule_and_takes_its_link() {
        let link = std::env::temp_dir().join(format!("acrl-simdev-{}", std::process::id()));
        let l = link.clone();
        let unplug = SimDeviceOptions { unplug_after_s: Some(0.5), ..Default::default() };
        let t = std::thread::spawn(move || run_sim_device("dynamixel", &l, &unplug));
        let start = Instant::now();
        while std::fs::symlink_metadata(&link).is_err() {
            assert!(start.elapsed() < Duration::from_secs(2));
            std::thread::sleep(Duration::from_millis(5));
        }
        let cfg = Config::load(None, &[format!("devices.arm=dynamixel:{}", link.display())]).unwrap();
        preflight(&cfg).unwrap();
        let mut arm = open_arm(&cfg).unwrap().unwrap();
        assert!((arm.theta()[0] - cfg.arm.theta_0).abs() <= HOME_TOLERANCE, "homed");
        t.join().unwrap().unwrap();
        assert!(start.elapsed() >= Duration::from_millis(500));
        assert!(std::fs::symlink_metadata(&link).is_err());
        let e = arm.sense().unwrap_err();
        assert_eq!(e.kind, FaultKind::Gone, "{e}");
        let e = preflight(&cfg).unwrap_err().to_string();
        assert!(e.starts_with("devices.arm: "), "{e}");
        let none = SimDeviceOptions::default();
        assert!(
            run_sim_device("nao", &link, &none)
                .unwrap_err()
                .to_string()
                .contains("expected dynamixel or myo")
        );
        let bad = |o: SimDeviceOptions| run_sim_device("dynamixel", &link, &o).unwrap_err().to_string();
        let ids = |ids: &[u8]| SimDeviceOptions { ids: ids.to_vec(), ..Default::default() };
        assert!(bad(ids(&[1, 2, 1])).contains("--ids: 1 is given twice"));
        assert!(bad(ids(&[1, 254])).contains("--ids: 254 is not a servo id"));
        let e = bad(SimDeviceOptions { unplug_id: Some(3), ..ids(&[1, 2, 3]) });
        assert!(e.contains("--unplug-id 3 needs --unplug-after"), "{e}");
        let e = bad(SimDeviceOptions { unplug_id: Some(4), unplug_after_s: Some(1.0), ..ids(&[1, 2, 3]) });
        assert!(e.contains("--unplug-id 4: no servo of the chain has that id"), "{e}");
        let e = run_sim_device("myo", &link, &ids(&[1])).unwrap_err().to_string();
        assert!(e.contains("are for a dynamixel chain"), "{e}");
        assert!(std::fs::symlink_metadata(&link).is_err(), "nothing was served");
    }

    /// The variable that makes [`sim_device_child`] serve a device (at the path it holds).
    const CHILD_LINK: &str = "ACRL_TEST_SIM_DEVICE_LINK";

    /// Not a test by itself: the child process of the next test.
    #[test]
    fn sim_device_child() {
        if let Ok(link) = std::env::var(CHILD_LINK) {
            run_sim_device("myo", Path::new(&link), &SimDeviceOptions::default()).unwrap();
        }
    }

    #[test]
    fn a_simulated_device_ends_cleanly_on_sigterm() {
        let link = std::env::temp_dir().join(format!("acrl-simdev-{}-term", std::process::id()));
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "sim::tests::sim_device_child", "--nocapture", "--test-threads=1"])
            .env(CHILD_LINK, &link)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while std::fs::symlink_metadata(&link).is_err() {
            assert!(start.elapsed() < Duration::from_secs(5), "the child never linked its device");
            std::thread::sleep(Duration::from_millis(5));
        }
        let pid = rustix::process::Pid::from_raw(child.id() as i32).unwrap();
        rustix::process::kill_process(pid, rustix::process::Signal::TERM).unwrap();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > Duration::from_secs(10) {
                let _ = child.kill();
                panic!("the simulated device ignored SIGTERM");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        assert!(status.success(), "{status}");
        assert!(std::fs::symlink_metadata(&link).is_err(), "the link goes with the device");
    }
}
