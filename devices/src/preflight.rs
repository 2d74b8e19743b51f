//! The check, before any process of a run starts, that the devices its configuration names
//! are there: a missing device is an error at the command line, not in a role's log once the
//! run has started. Each error says which key names what.

use super::replay::{EmgRecording, ReplayError};
use super::{myo_needs_realtime, seconds};
use acrl_shared::Config;
use acrl_shared::devices::{ArmBackend, DeviceTextError, EmgBackend};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why a run's devices are not ready; each names the key and the device at fault.
#[derive(Debug, thiserror::Error)]
pub enum PreflightError {
    /// A serial device that is not there.
    #[error("{key}: {}: no such serial device (is it plugged in?)", path.display())]
    NoSerialDevice {
        /// The key that names it.
        key: &'static str,
        /// The device.
        path: PathBuf,
    },
    /// A NAOqi URL that does not parse.
    #[error("devices.arm: {0}")]
    NaoUrl(#[source] DeviceTextError),
    /// A NAOqi host name that does not resolve.
    #[error("devices.arm = nao:{url}: cannot resolve {host}: {source}")]
    Unresolved {
        /// The URL.
        url: String,
        /// Its host.
        host: String,
        /// Why.
        source: std::io::Error,
    },
    /// A NAOqi port that takes no connection.
    #[error(
        "devices.arm = nao:{url}: NAOqi is not reachable ({why}); is the Nao on, or `acrl sim-device nao` running?"
    )]
    Unreachable {
        /// The URL.
        url: String,
        /// The last connection's error.
        why: String,
    },
    /// An armband asked to keep up with lockstep.
    #[error("{}", myo_needs_realtime(.0))]
    MyoInLockstep(PathBuf),
    /// A replay file that does not load.
    #[error("devices.emg: {0}")]
    Replay(#[from] ReplayError),
    /// A replay too short for the lockstep run, which would run out of EMG.
    #[error(
        "devices.emg: {}: {held} samples, but {steps} lockstep ticks take {needed}: set \
         devices.replay.repeat = true, or run fewer steps",
        file.display()
    )]
    ReplayTooShort {
        /// The file.
        file: PathBuf,
        /// Its samples.
        held: u64,
        /// The run's steps.
        steps: u64,
        /// The samples they take.
        needed: u64,
    },
}

/// Checks that the devices `cfg` names are there: the serial devices exist, a Nao answers, a
/// replay file loads (and, in lockstep without `devices.replay.repeat`, holds the EMG of every
/// tick); an armband is not asked to keep up with lockstep.
pub fn preflight(cfg: &Config) -> Result<(), PreflightError> {
    let exists = |key: &'static str, path: &Path| {
        if std::fs::metadata(path).is_ok() {
            Ok(())
        } else {
            Err(PreflightError::NoSerialDevice { key, path: path.to_path_buf() })
        }
    };
    match &cfg.devices.arm {
        ArmBackend::Dynamixel { path } => exists("devices.arm", path)?,
        ArmBackend::Nao { url } => reachable(url, seconds(cfg.devices.nao.connect_timeout_s))?,
        // A ROS 2 arm is found through Zenoh when the arm opens its session.
        ArmBackend::Sim | ArmBackend::ThreeLink | ArmBackend::Ros2 { .. } => {}
    }
    let lockstep = cfg.run.mode == acrl_shared::Mode::Lockstep;
    match &cfg.devices.emg {
        EmgBackend::Sim => Ok(()),
        EmgBackend::Myo { path } if lockstep => Err(PreflightError::MyoInLockstep(path.clone())),
        EmgBackend::Myo { path } => exists("devices.emg", path),
        EmgBackend::Zenoh { .. } => Ok(()),
        EmgBackend::Replay { file } => {
            let rec = EmgRecording::load(file)?;
            // In lockstep the last tick, steps - 1, takes the samples through tick `steps`.
            let needed =
                acrl_emg::samples_through_tick(cfg.run.steps, cfg.emg.sample_rate_hz, cfg.run.rate_hz);
            let held = rec.samples.len() as u64;
            if lockstep && !cfg.devices.replay.repeat && held < needed {
                return Err(PreflightError::ReplayTooShort {
                    file: file.clone(),
                    held,
                    steps: cfg.run.steps,
                    needed,
                });
            }
            Ok(())
        }
    }
}

/// Whether NAOqi's port at `url` takes a connection within `timeout`.
fn reachable(url: &str, timeout: Duration) -> Result<(), PreflightError> {
    use std::net::{TcpStream, ToSocketAddrs};
    let (host, port) = ArmBackend::naoqi_address(url).map_err(PreflightError::NaoUrl)?;
    let addrs = (host.as_str(), port).to_socket_addrs().map_err(|source| PreflightError::Unresolved {
        url: url.to_string(),
        host: host.clone(),
        source,
    })?;
    let mut last = None;
    for addr in addrs {
        match TcpStream::connect_timeout(&addr, timeout.max(Duration::from_millis(1))) {
            Ok(_) => return Ok(()),
            Err(e) => last = Some(e),
        }
    }
    let why = last.map_or("no address".to_string(), |e| e.to_string());
    Err(PreflightError::Unreachable { url: url.to_string(), why })
}
