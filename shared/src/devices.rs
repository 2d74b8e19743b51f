//! Which device drives the joint and which produces the EMG, and the settings of each hardware
//! backend: a Dynamixel X-series servo (Protocol 2.0), a Myo armband through a BLED112 dongle,
//! and the replay of recorded EMG. Moving from simulation to hardware is a change of
//! `devices.arm` / `devices.emg` (or `acrl run --arm ... --emg ...`), never of code.

use crate::joints::JointSpec;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// What moves the joint.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ArmBackend {
    /// The simulated joints of `processes/arm`, each on its own (ideal or physical, as
    /// `arm.physical` says).
    Sim,
    /// The simulated three-link arm with dynamics (`sim:three_link`).
    ThreeLink,
    /// One joint of a Dynamixel X-series servo on the serial device `path`.
    Dynamixel {
        /// The serial device, e.g. `/dev/ttyUSB0`.
        path: PathBuf,
    },
    /// One joint of an Aldebaran Nao (the paper's robot) through NAOqi at `url`.
    Nao {
        /// NAOqi's address, `tcp://HOST:PORT`.
        url: String,
    },
    /// A ros2_control arm on Zenoh (rmw_zenoh): goals to the forward position controller
    /// `controller`, angles from `/joint_states`.
    Ros2 {
        /// The controller's ROS 2 name, e.g. `/forward_position_controller`.
        controller: String,
    },
}

impl ArmBackend {
    /// The host and port of a NAOqi URL `tcp://HOST:PORT`.
    pub fn naoqi_address(url: &str) -> Result<(String, u16), DeviceTextError> {
        let given = || url.to_string();
        let rest = url.strip_prefix("tcp://").ok_or_else(|| DeviceTextError::NaoScheme { url: given() })?;
        let (host, port) =
            rest.rsplit_once(':').ok_or_else(|| DeviceTextError::NaoNoPort { url: given() })?;
        let port = port.parse::<u16>().map_err(|source| DeviceTextError::NaoPort {
            url: given(),
            port: port.to_string(),
            source,
        })?;
        if host.is_empty() {
            return Err(DeviceTextError::NaoNoHost { url: given() });
        }
        Ok((host.to_string(), port))
    }
}

/// Where the raw EMG comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum EmgBackend {
    /// The simulated person of `processes/emg`.
    Sim,
    /// A Myo armband through the BLED112 dongle on the serial device `path`.
    Myo {
        /// The dongle's serial device, e.g. `/dev/ttyACM0`.
        path: PathBuf,
    },
    /// A recording: an earlier run's `recording.mcap`, or a CSV of 8-channel samples.
    Replay {
        /// The file.
        file: PathBuf,
    },
    /// An acquisition process on another host, on Zenoh: raw samples of the 8 channels as
    /// `std_msgs/msg/Float64MultiArray` on the ROS 2 topic `topic` (the session of
    /// `[devices.ros2]`).
    Zenoh {
        /// The topic, e.g. `/emg`.
        topic: String,
    },
}

/// Why a device's text does not parse: a backend (`devices.arm`, `devices.emg`, `--arm`,
/// `--emg`), a NAOqi URL or a Bluetooth address. Each names the text at fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DeviceTextError {
    /// A backend that is none of the arm's.
    #[error(
        "`{text}` is not an arm backend: expected sim, sim:three_link, dynamixel:PATH, nao:tcp://HOST:PORT or ros2:CONTROLLER"
    )]
    UnknownArm {
        /// The text given.
        text: String,
    },
    /// A backend that is none of the EMG's.
    #[error("`{text}` is not an EMG backend: expected sim, myo:PATH, replay:FILE or zenoh:TOPIC")]
    UnknownEmg {
        /// The text given.
        text: String,
    },
    /// A backend `kind:` with nothing after the colon.
    #[error("`{text}`: {kind}: needs {what}, e.g. {kind}:{}", example(.kind))]
    NoPath {
        /// The text given.
        text: String,
        /// The backend, e.g. `dynamixel`.
        kind: &'static str,
        /// What must follow the colon, e.g. `a serial device`.
        what: &'static str,
    },
    /// A controller's name that is not a ROS 2 name.
    #[error(
        "`{name}` is not a ROS 2 name: letters, digits and `_` in parts separated by `/`, \
         e.g. /forward_position_controller"
    )]
    Ros2Name {
        /// The name given.
        name: String,
    },
    /// A NAOqi URL that does not start with `tcp://`.
    #[error("`{url}`: a NAOqi URL is tcp://HOST:PORT")]
    NaoScheme {
        /// The URL given.
        url: String,
    },
    /// A NAOqi URL without a port.
    #[error("`{url}`: no port (NAOqi listens on 9559)")]
    NaoNoPort {
        /// The URL given.
        url: String,
    },
    /// A NAOqi URL whose port is no number of 0 to 65535.
    #[error("`{url}`: `{port}` is not a port")]
    NaoPort {
        /// The URL given.
        url: String,
        /// Its port part.
        port: String,
        /// Why the port does not parse.
        source: std::num::ParseIntError,
    },
    /// A NAOqi URL without a host.
    #[error("`{url}`: no host")]
    NaoNoHost {
        /// The URL given.
        url: String,
    },
    /// A Bluetooth address not of six two-digit hexadecimal bytes.
    #[error("`{text}` is not a Bluetooth address like d4:f5:13:7a:2b:01")]
    BluetoothAddress {
        /// The text given.
        text: String,
    },
}

/// Splits `kind:rest` and refuses an empty `rest`.
/// `name` as a fully qualified ROS 2 name (a leading `/` added where it has none), or the
/// error naming it: parts of letters, digits and `_`, none starting with a digit.
pub fn ros2_name(name: &str) -> Result<String, DeviceTextError> {
    let bad = || DeviceTextError::Ros2Name { name: name.to_string() };
    let rest = name.strip_prefix('/').unwrap_or(name);
    for part in rest.split('/') {
        let ok = part.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(bad());
        }
    }
    Ok(format!("/{rest}"))
}

fn with_path<'a>(
    text: &'a str,
    kind: &'static str,
    what: &'static str,
) -> Result<Option<&'a str>, DeviceTextError> {
    match text.strip_prefix(kind).and_then(|r| r.strip_prefix(':')) {
        Some("") => Err(DeviceTextError::NoPath { text: text.to_string(), kind, what }),
        Some(rest) => Ok(Some(rest)),
        None => Ok(None),
    }
}

fn example(kind: &str) -> &'static str {
    match kind {
        "dynamixel" => "/dev/ttyUSB0",
        "nao" => "tcp://nao.local:9559",
        "ros2" => "/forward_position_controller",
        "myo" => "/dev/ttyACM0",
        "zenoh" => "/emg",
        _ => "runs/a/recording.mcap",
    }
}

impl FromStr for ArmBackend {
    type Err = DeviceTextError;

    /// `sim`, `sim:three_link`, `dynamixel:PATH`, `nao:tcp://HOST:PORT` or `ros2:CONTROLLER`.
    fn from_str(text: &str) -> Result<Self, DeviceTextError> {
        if text == "sim" {
            return Ok(Self::Sim);
        }
        if text == "sim:three_link" {
            return Ok(Self::ThreeLink);
        }
        if let Some(path) = with_path(text, "dynamixel", "a serial device")? {
            return Ok(Self::Dynamixel { path: path.into() });
        }
        if let Some(url) = with_path(text, "nao", "NAOqi's URL")? {
            Self::naoqi_address(url)?;
            return Ok(Self::Nao { url: url.to_string() });
        }
        if let Some(name) = with_path(text, "ros2", "the controller's name")? {
            return Ok(Self::Ros2 { controller: ros2_name(name)? });
        }
        Err(DeviceTextError::UnknownArm { text: text.to_string() })
    }
}

impl FromStr for EmgBackend {
    type Err = DeviceTextError;

    /// `sim`, `myo:PATH`, `replay:FILE` or `zenoh:TOPIC`.
    fn from_str(text: &str) -> Result<Self, DeviceTextError> {
        if text == "sim" {
            return Ok(Self::Sim);
        }
        if let Some(path) = with_path(text, "myo", "the dongle's serial device")? {
            return Ok(Self::Myo { path: path.into() });
        }
        if let Some(file) = with_path(text, "replay", "a recording.mcap or a CSV file")? {
            return Ok(Self::Replay { file: file.into() });
        }
        if let Some(topic) = with_path(text, "zenoh", "a ROS 2 topic")? {
            return Ok(Self::Zenoh { topic: ros2_name(topic)? });
        }
        Err(DeviceTextError::UnknownEmg { text: text.to_string() })
    }
}

impl fmt::Display for ArmBackend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim => write!(f, "sim"),
            Self::ThreeLink => write!(f, "sim:three_link"),
            Self::Dynamixel { path } => write!(f, "dynamixel:{}", path.display()),
            Self::Nao { url } => write!(f, "nao:{url}"),
            Self::Ros2 { controller } => write!(f, "ros2:{controller}"),
        }
    }
}

impl fmt::Display for EmgBackend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim => write!(f, "sim"),
            Self::Myo { path } => write!(f, "myo:{}", path.display()),
            Self::Replay { file } => write!(f, "replay:{}", file.display()),
            Self::Zenoh { topic } => write!(f, "zenoh:{topic}"),
        }
    }
}

impl TryFrom<String> for ArmBackend {
    type Error = DeviceTextError;
    fn try_from(text: String) -> Result<Self, DeviceTextError> {
        text.parse()
    }
}

impl TryFrom<String> for EmgBackend {
    type Error = DeviceTextError;
    fn try_from(text: String) -> Result<Self, DeviceTextError> {
        text.parse()
    }
}

impl From<ArmBackend> for String {
    fn from(b: ArmBackend) -> Self {
        b.to_string()
    }
}

impl From<EmgBackend> for String {
    fn from(b: EmgBackend) -> Self {
        b.to_string()
    }
}

/// The hardware backends and their settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceParams {
    /// What moves the joint: `sim` or `dynamixel:PATH`.
    pub arm: ArmBackend,
    /// Where the EMG comes from: `sim`, `myo:PATH` or `replay:FILE`.
    pub emg: EmgBackend,
    /// The Dynamixel servo, used when `arm` is `dynamixel:PATH`.
    pub dynamixel: DynamixelParams,
    /// The Nao, used when `arm` is `nao:tcp://HOST:PORT`.
    pub nao: NaoParams,
    /// The ros2_control arm, used when `arm` is `ros2:CONTROLLER` (left out of a resolved
    /// configuration while it has its defaults).
    #[serde(default, skip_serializing_if = "Ros2ArmParams::is_default")]
    pub ros2: Ros2ArmParams,
    /// The Myo armband, used when `emg` is `myo:PATH`.
    pub myo: MyoParams,
    /// The replay, used when `emg` is `replay:FILE`.
    pub replay: ReplayParams,
}

/// One joint of a Dynamixel X-series servo in position control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamixelParams {
    /// The bus's baud rate (the X-series factory setting: 57600).
    pub baud: u32,
    /// The servo's id on the bus (factory setting: 1).
    pub id: u8,
    /// Position ticks per revolution (X-series: 4096).
    pub ticks_per_rev: u32,
    /// The tick at joint angle 0 rad (X-series centre: 2048).
    pub zero_tick: u32,
    /// 1 if the joint angle grows with the tick count, -1 if the servo is mounted the other way.
    pub direction: i8,
    /// Profile Velocity (control table 112) in units of 0.229 rev/min; 0 is the servo's maximum.
    pub profile_velocity: u32,
    /// Profile Acceleration (control table 108) in units of 214.577 rev/min²; 0 is unlimited.
    pub profile_acceleration: u32,
    /// How long one transfer (instruction and status) may take, milliseconds.
    pub timeout_ms: f64,
    /// Consecutive failed transfers after which the servo counts as lost.
    pub max_failures: u32,
    /// Move to `arm.theta_0` before the first tick.
    pub home: bool,
    /// How long the move to `arm.theta_0` may take, seconds.
    pub home_timeout_s: f64,
}

/// One joint of a Nao through NAOqi's `ALMotion`, driven by a bridge process on the official
/// Python binding (`qi`), since no NAOqi client for Rust is published.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NaoParams {
    /// The joint (`LElbowRoll`, the paper's).
    pub joint: String,
    /// `fractionMaxSpeed` of every `setAngles`, in (0, 1].
    pub speed: f64,
    /// The joint's stiffness while the run goes, in (0, 1]; 0 at the end.
    pub stiffness: f64,
    /// The Python interpreter that has the `qi` and `acrl_node` packages.
    pub python: String,
    /// How long one call to NAOqi may take, milliseconds.
    pub timeout_ms: f64,
    /// How long connecting may take, seconds.
    pub connect_timeout_s: f64,
}

/// The Zenoh session of the devices on ROS 2 (an arm that `--arm ros2:` drives, EMG that
/// `--emg zenoh:` takes). An arm that ROS 2 drives (ros2_control), reached on Zenoh as rmw_zenoh reaches it: the
/// goals of every joint, in the joints' order, as one `std_msgs/msg/Float64MultiArray` on
/// `CONTROLLER/commands` (a forward position controller), the angles from
/// `sensor_msgs/msg/JointState` on `/joint_states` by the joints' names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2ArmParams {
    /// The Zenoh endpoints the arm connects to: by default rmw_zenoh's router on this host.
    #[serde(default = "default_ros2_connect")]
    pub connect: Vec<String>,
    /// The Zenoh endpoints it listens on (none by default: it connects).
    #[serde(default)]
    pub listen: Vec<String>,
    /// The ROS 2 domain (`ROS_DOMAIN_ID`).
    #[serde(default)]
    pub domain_id: u32,
    /// A Zenoh configuration file (JSON5) to use instead of `listen` and `connect`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zenoh_config: Option<PathBuf>,
    /// A sensed angle older than this holds the tick (a lost link): no goal is sent from it.
    #[serde(default = "default_state_timeout_ms")]
    pub state_timeout_ms: f64,
    /// How long the first joint state may take to come, seconds.
    #[serde(default = "default_ros2_connect_timeout_s")]
    pub connect_timeout_s: f64,
}

fn default_ros2_connect() -> Vec<String> {
    vec!["tcp/127.0.0.1:7447".to_string()]
}

fn default_state_timeout_ms() -> f64 {
    100.0
}

fn default_ros2_connect_timeout_s() -> f64 {
    10.0
}

impl Default for Ros2ArmParams {
    fn default() -> Self {
        Self {
            connect: default_ros2_connect(),
            listen: Vec::new(),
            domain_id: 0,
            zenoh_config: None,
            state_timeout_ms: default_state_timeout_ms(),
            connect_timeout_s: default_ros2_connect_timeout_s(),
        }
    }
}

impl Ros2ArmParams {
    /// Whether every setting is the default.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// A Myo armband through a BLED112 dongle (BGAPI over its USB serial port).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MyoParams {
    /// The dongle's baud rate (nominal: the BLED112 is USB CDC and ignores it).
    pub baud: u32,
    /// The armband's Bluetooth address, `aa:bb:cc:dd:ee:ff`; without it the first Myo found
    /// by a scan is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub address: Option<String>,
    /// How long the scan for a Myo may take, seconds.
    pub scan_timeout_s: f64,
    /// How long connecting may take, seconds.
    pub connect_timeout_s: f64,
    /// How long the dongle may take to answer a command, milliseconds.
    pub response_timeout_ms: f64,
    /// No EMG for this long and the armband counts as lost, milliseconds.
    pub data_timeout_ms: f64,
    /// Keep the armband from going to sleep when it is not on an arm.
    pub never_sleep: bool,
}

/// How replayed samples are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplayPace {
    /// At the times recorded with the samples.
    Recorded,
    /// By the ticks: each tick takes the samples the EMG rate gives it (as the simulated source
    /// does in lockstep), whatever their recorded times.
    Lockstep,
}

impl ReplayPace {
    /// The name used in configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::Recorded => "recorded",
            Self::Lockstep => "lockstep",
        }
    }
}

/// The replay of recorded raw EMG.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayParams {
    /// At the recorded times or by the ticks.
    pub pace: ReplayPace,
    /// Start again from the first sample when the recording ends (else the EMG stops).
    pub repeat: bool,
    /// Every replayed value is multiplied by this.
    pub gain: f64,
}

/// What a device needs of a joint that the joint does not have: the joint (by its place),
/// the key (below the joint's entry, or below `devices` for the one joint) and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDeviceError {
    /// The joint's index, `None` for a setting of the whole device.
    pub joint: Option<usize>,
    /// The key, e.g. `servo.id` (or `dynamixel.zero_tick` for the one joint).
    pub key: String,
    /// What is wrong.
    pub problem: String,
}

/// A parameter at fault: its key below `devices` and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceParamsError {
    /// The key, e.g. `dynamixel.zero_tick`.
    pub key: &'static str,
    /// What is wrong with its value.
    pub problem: String,
}

impl fmt::Display for DeviceParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for DeviceParamsError {}

fn check(ok: bool, key: &'static str, problem: impl FnOnce() -> String) -> Result<(), DeviceParamsError> {
    if ok { Ok(()) } else { Err(DeviceParamsError { key, problem: problem() }) }
}

fn positive(v: f64, key: &'static str) -> Result<(), DeviceParamsError> {
    check(v.is_finite() && v > 0.0, key, || format!("{v} must be > 0"))
}

/// The ids a Protocol 2.0 servo can have (254 is the broadcast id, 253 is reserved).
pub const DYNAMIXEL_IDS: std::ops::RangeInclusive<u8> = 0..=252;

/// The largest Profile Velocity / Profile Acceleration an X-series servo accepts.
pub const DYNAMIXEL_PROFILE_MAX: u32 = 32767;

/// Parses a Bluetooth address `aa:bb:cc:dd:ee:ff` (most significant byte first, as printed)
/// into its six bytes in the same order.
pub fn parse_bluetooth_address(text: &str) -> Result<[u8; 6], DeviceTextError> {
    let parts: Vec<&str> = text.split(':').collect();
    let bad = || DeviceTextError::BluetoothAddress { text: text.to_string() };
    if parts.len() != 6 {
        return Err(bad());
    }
    let mut out = [0u8; 6];
    for (o, p) in out.iter_mut().zip(&parts) {
        if p.len() != 2 {
            return Err(bad());
        }
        *o = u8::from_str_radix(p, 16).map_err(|_| bad())?;
    }
    Ok(out)
}

impl DynamixelParams {
    /// The one joint's servo: `id`, `direction` and `zero_tick`.
    pub fn servo(&self) -> crate::joints::Servo {
        crate::joints::Servo { id: self.id, direction: self.direction, zero_tick: self.zero_tick }
    }

    /// The tick of joint angle `theta` on `servo` (unrounded, unclamped).
    pub fn tick_of(&self, servo: crate::joints::Servo, theta: f64) -> f64 {
        let ticks_per_rad = f64::from(self.ticks_per_rev) / std::f64::consts::TAU;
        f64::from(servo.zero_tick) + f64::from(servo.direction) * theta * ticks_per_rad
    }
}

impl DeviceParams {
    /// Checks every backend's settings (even of the backends not selected, so that switching
    /// to one never meets a bad value). Keys are below `devices`.
    pub fn validate(&self) -> Result<(), DeviceParamsError> {
        let n = &self.nao;
        check(n.speed > 0.0 && n.speed <= 1.0, "nao.speed", || format!("{} must be in (0, 1]", n.speed))?;
        check(n.stiffness > 0.0 && n.stiffness <= 1.0, "nao.stiffness", || {
            format!("{} must be in (0, 1]", n.stiffness)
        })?;
        check(!n.joint.is_empty(), "nao.joint", || "must name a joint".into())?;
        check(!n.python.is_empty(), "nao.python", || "must name a Python interpreter".into())?;
        positive(n.timeout_ms, "nao.timeout_ms")?;
        positive(n.connect_timeout_s, "nao.connect_timeout_s")?;
        positive(self.ros2.state_timeout_ms, "ros2.state_timeout_ms")?;
        positive(self.ros2.connect_timeout_s, "ros2.connect_timeout_s")?;
        let d = &self.dynamixel;
        check(d.baud > 0, "dynamixel.baud", || format!("{} must be > 0", d.baud))?;
        check(d.ticks_per_rev >= 2, "dynamixel.ticks_per_rev", || {
            format!("{} must be at least 2", d.ticks_per_rev)
        })?;
        check(d.profile_velocity <= DYNAMIXEL_PROFILE_MAX, "dynamixel.profile_velocity", || {
            format!("{} must be at most {DYNAMIXEL_PROFILE_MAX}", d.profile_velocity)
        })?;
        check(d.profile_acceleration <= DYNAMIXEL_PROFILE_MAX, "dynamixel.profile_acceleration", || {
            format!("{} must be at most {DYNAMIXEL_PROFILE_MAX}", d.profile_acceleration)
        })?;
        positive(d.timeout_ms, "dynamixel.timeout_ms")?;
        check(d.max_failures >= 1, "dynamixel.max_failures", || format!("{} must be >= 1", d.max_failures))?;
        positive(d.home_timeout_s, "dynamixel.home_timeout_s")?;
        let m = &self.myo;
        check(m.baud > 0, "myo.baud", || format!("{} must be > 0", m.baud))?;
        if let Some(a) = &m.address {
            parse_bluetooth_address(a)
                .map_err(|e| DeviceParamsError { key: "myo.address", problem: e.to_string() })?;
        }
        positive(m.scan_timeout_s, "myo.scan_timeout_s")?;
        positive(m.connect_timeout_s, "myo.connect_timeout_s")?;
        positive(m.response_timeout_ms, "myo.response_timeout_ms")?;
        positive(m.data_timeout_ms, "myo.data_timeout_ms")?;

        let r = &self.replay;
        check(r.gain.is_finite() && r.gain != 0.0, "replay.gain", || {
            format!("{} must be finite and not 0", r.gain)
        })
    }
}

impl DeviceParams {
    /// Checks what the devices need of the joints: each joint's servo has an id of its own,
    /// a direction of 1 or -1, and maps the joint's limits to ticks it can reach (for any
    /// backend, so that a switch to a servo never meets a bad value); on a Nao, every joint is
    /// one of its left arm's.
    pub fn validate_joints(&self, joints: &[JointSpec]) -> Result<(), JointDeviceError> {
        let one = joints.len() == 1;
        let d = &self.dynamixel;
        let top = f64::from(d.ticks_per_rev - 1);
        let fault = |i: usize, chain_key: &str, one_key: &str, problem: String| JointDeviceError {
            joint: (!one).then_some(i),
            key: if one { one_key.to_string() } else { chain_key.to_string() },
            problem,
        };
        for (i, j) in joints.iter().enumerate() {
            let s = j.servo;
            if !DYNAMIXEL_IDS.contains(&s.id) {
                let p =
                    format!("{} is not a servo id (0..=252; 253 is reserved, 254 is the broadcast id)", s.id);
                return Err(fault(i, "servo.id", "dynamixel.id", p));
            }
            if let Some(o) = joints[..i].iter().position(|o| o.servo.id == s.id) {
                return Err(fault(
                    i,
                    "servo.id",
                    "dynamixel.id",
                    format!("{} is also the id of joint {o}", s.id),
                ));
            }
            if s.direction != 1 && s.direction != -1 {
                let p = format!("{} must be 1 or -1", s.direction);
                return Err(fault(i, "servo.direction", "dynamixel.direction", p));
            }
            if s.zero_tick >= d.ticks_per_rev {
                let p = format!("{} must be below ticks_per_rev = {}", s.zero_tick, d.ticks_per_rev);
                return Err(fault(i, "servo.zero_tick", "dynamixel.zero_tick", p));
            }
            for (limit, theta) in [("theta_min", j.arm.theta_min), ("theta_max", j.arm.theta_max)] {
                let tick = d.tick_of(s, theta);
                if !(0.0..=top).contains(&tick) {
                    let p = format!(
                        "{} puts {limit} = {theta} rad of joint '{}' at tick {tick:.0}, outside the servo's 0..={top}",
                        s.zero_tick, j.name
                    );
                    return Err(fault(i, "servo.zero_tick", "dynamixel.zero_tick", p));
                }
            }
        }
        if matches!(self.arm, ArmBackend::Nao { .. }) {
            for (i, j) in joints.iter().enumerate() {
                let Some(nao) = nao_joint(&j.name) else {
                    let names: Vec<&str> = NAO_LEFT_ARM.iter().map(|n| n.name).collect();
                    let p =
                        format!("'{}' is not a joint of the Nao's left arm ({})", j.name, names.join(", "));
                    return Err(fault(i, "name", "nao.joint", p));
                };
                let (lo, hi) = nao.limits();
                if j.arm.theta_min < lo || j.arm.theta_max > hi {
                    let p = format!(
                        "[{}, {}] rad is outside {}'s range [{lo}, {hi}] (in the paper's sign)",
                        j.arm.theta_min, j.arm.theta_max, j.name
                    );
                    return Err(fault(i, "theta_max", "nao.joint", p));
                }
            }
        }
        Ok(())
    }
}

/// A joint of the Nao's left arm: NAOqi's name, the sign from the paper's `theta` to NAOqi's
/// angle, and NAOqi's range, rad (Aldebaran's Nao H25 documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NaoJoint {
    /// NAOqi's name.
    pub name: &'static str,
    /// NAOqi's angle is `sign * theta`.
    pub sign: f64,
    /// NAOqi's lower limit.
    pub min: f64,
    /// NAOqi's upper limit.
    pub max: f64,
}

impl NaoJoint {
    /// The range in the paper's sign, `theta = sign * angle`.
    pub fn limits(&self) -> (f64, f64) {
        let (a, b) = (self.sign * self.min, self.sign * self.max);
        (a.min(b), a.max(b))
    }
}

/// The joints of the Nao's left arm, shoulder to hand. The elbow roll is negative on the Nao;
/// the paper uses its magnitude, so its sign is -1 (Section 4's limits are its magnitudes).
pub const NAO_LEFT_ARM: [NaoJoint; 6] = [
    NaoJoint { name: "LShoulderPitch", sign: 1.0, min: -2.0857, max: 2.0857 },
    NaoJoint { name: "LShoulderRoll", sign: 1.0, min: -0.3142, max: 1.3265 },
    NaoJoint { name: "LElbowYaw", sign: 1.0, min: -2.0857, max: 2.0857 },
    NaoJoint { name: "LElbowRoll", sign: -1.0, min: -1.5446, max: -0.0349 },
    NaoJoint { name: "LWristYaw", sign: 1.0, min: -1.8238, max: 1.8238 },
    NaoJoint { name: "LHand", sign: 1.0, min: 0.0, max: 1.0 },
];

/// The left-arm joint of that name.
pub fn nao_joint(name: &str) -> Option<NaoJoint> {
    NAO_LEFT_ARM.iter().copied().find(|j| j.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;

    #[test]
    fn backends_parse_and_print_back() {
        for text in ["sim", "dynamixel:/dev/ttyUSB0", "nao:tcp://nao.local:9559", "ros2:/arm/fpc"] {
            assert_eq!(text.parse::<ArmBackend>().unwrap().to_string(), text);
        }
        for bad in ["nao:nao.local:9559", "nao:tcp://nao.local", "nao:tcp://:9559", "nao:tcp://h:port"] {
            let e = bad.parse::<ArmBackend>().unwrap_err().to_string();
            assert!(e.contains(bad.strip_prefix("nao:").unwrap()), "{bad}: {e}");
        }
        for text in ["sim", "myo:/dev/ttyACM0", "replay:runs/a/recording.mcap", "replay:emg.csv"] {
            assert_eq!(text.parse::<EmgBackend>().unwrap().to_string(), text);
        }
        assert_eq!(
            "dynamixel:/tmp/x".parse::<ArmBackend>().unwrap(),
            ArmBackend::Dynamixel { path: "/tmp/x".into() }
        );
        let e = "dynamixel:".parse::<ArmBackend>().unwrap_err().to_string();
        assert!(e.contains("needs a serial device"), "{e}");
        let e = "nao".parse::<ArmBackend>().unwrap_err().to_string();
        assert!(
            e.contains("sim, sim:three_link, dynamixel:PATH, nao:tcp://HOST:PORT or ros2:CONTROLLER"),
            "{e}"
        );
        assert_eq!("sim:three_link".parse::<ArmBackend>().unwrap(), ArmBackend::ThreeLink);
        let e = "myo".parse::<EmgBackend>().unwrap_err().to_string();
        assert!(e.contains("myo:PATH"), "{e}");
    }

    #[test]
    fn refusals_say_what_to_write() {
        let arm = |text: &str| text.parse::<ArmBackend>().unwrap_err().to_string();
        assert_eq!(
            arm("dynamixel:"),
            "`dynamixel:`: dynamixel: needs a serial device, e.g. dynamixel:/dev/ttyUSB0"
        );
        assert_eq!(arm("nao:nao.local:9559"), "`nao.local:9559`: a NAOqi URL is tcp://HOST:PORT");
        assert_eq!(arm("nao:tcp://nao.local"), "`tcp://nao.local`: no port (NAOqi listens on 9559)");
        assert_eq!(arm("nao:tcp://h:port"), "`tcp://h:port`: `port` is not a port");
        assert_eq!(arm("nao:tcp://:9559"), "`tcp://:9559`: no host");
        assert_eq!(
            "ros2:forward_position_controller".parse::<ArmBackend>().unwrap(),
            ArmBackend::Ros2 { controller: "/forward_position_controller".into() }
        );
        for bad in ["ros2:/arm//fpc", "ros2:/arm/", "ros2:2fpc", "ros2:f-p-c"] {
            assert!(arm(bad).contains("is not a ROS 2 name"), "{bad}: {}", arm(bad));
        }
        assert_eq!(
            arm("servo"),
            "`servo` is not an arm backend: expected sim, sim:three_link, dynamixel:PATH, nao:tcp://HOST:PORT or ros2:CONTROLLER"
        );
        let emg = |text: &str| text.parse::<EmgBackend>().unwrap_err().to_string();
        assert_eq!(
            emg("replay:"),
            "`replay:`: replay: needs a recording.mcap or a CSV file, e.g. replay:runs/a/recording.mcap"
        );
        assert_eq!(
            emg("myo"),
            "`myo` is not an EMG backend: expected sim, myo:PATH, replay:FILE or zenoh:TOPIC"
        );
        assert_eq!("zenoh:emg".parse::<EmgBackend>().unwrap(), EmgBackend::Zenoh { topic: "/emg".into() });
        assert_eq!(
            parse_bluetooth_address("d4:f5").unwrap_err().to_string(),
            "`d4:f5` is not a Bluetooth address like d4:f5:13:7a:2b:01"
        );
    }

    #[test]
    fn the_paper_config_uses_the_simulations() {
        let c = Config::paper();
        assert_eq!(c.devices.arm, ArmBackend::Sim);
        assert_eq!(c.devices.emg, EmgBackend::Sim);
        assert_eq!((c.devices.dynamixel.baud, c.devices.dynamixel.id), (57600, 1));
        assert_eq!(c.devices.myo.address, None);
        c.devices.validate().unwrap();
        c.devices.validate_joints(&c.joints()).unwrap();
    }

    #[test]
    fn backends_are_chosen_by_configuration() {
        let c = Config::load(
            None,
            &["devices.arm=dynamixel:/dev/ttyUSB1".into(), "devices.emg=replay:old/recording.mcap".into()],
        )
        .unwrap();
        assert_eq!(c.devices.arm, ArmBackend::Dynamixel { path: "/dev/ttyUSB1".into() });
        assert_eq!(c.devices.emg, EmgBackend::Replay { file: "old/recording.mcap".into() });
        let e = Config::load(None, &["devices.emg=bluetooth".into()]).unwrap_err();
        assert_eq!(e.key, "devices.emg", "{e}");
        assert!(e.message.contains("bluetooth"), "{e}");
        let c = Config::load(None, &["devices.myo.address=\"d4:f5:13:7a:2b:01\"".into()]).unwrap();
        assert_eq!(c.devices.myo.address.as_deref(), Some("d4:f5:13:7a:2b:01"));
        assert_eq!(Config::from_resolved(&c.to_toml(), "x").unwrap(), c);
    }

    #[test]
    fn bad_values_name_their_key() {
        let c = Config::paper();
        let bad = |f: &dyn Fn(&mut DeviceParams)| {
            let mut d = c.devices.clone();
            f(&mut d);
            d.validate().unwrap_err()
        };
        let bad_joint = |set: &str| Config::load(None, &[set.into()]).unwrap_err();
        assert_eq!(bad_joint("devices.dynamixel.id=254").key, "devices.dynamixel.id");
        assert_eq!(bad_joint("devices.dynamixel.direction=0").key, "devices.dynamixel.direction");
        assert_eq!(bad_joint("devices.dynamixel.zero_tick=5000").key, "devices.dynamixel.zero_tick");
        let e = bad_joint("devices.dynamixel.zero_tick=4000");
        assert!(e.message.contains("theta_max"), "{e}");
        assert_eq!(bad(&|d| d.dynamixel.timeout_ms = 0.0).key, "dynamixel.timeout_ms");
        assert_eq!(bad(&|d| d.dynamixel.profile_velocity = 40000).key, "dynamixel.profile_velocity");
        assert_eq!(bad(&|d| d.myo.address = Some("d4:f5:13".into())).key, "myo.address");
        assert_eq!(bad(&|d| d.myo.data_timeout_ms = -1.0).key, "myo.data_timeout_ms");
        assert_eq!(bad(&|d| d.replay.gain = f64::NAN).key, "replay.gain");
        let e = Config::load(None, &["devices.dynamixel.direction=2".into()]).unwrap_err();
        assert_eq!((e.key.as_str(), e.origin.as_str()), ("devices.dynamixel.direction", "--set"), "{e}");
    }

    #[test]
    fn the_example_overlays_select_the_hardware() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let c = Config::load(Some(&dir.join("dynamixel.toml")), &[]).unwrap();
        assert_eq!(c.devices.arm, ArmBackend::Dynamixel { path: "/dev/ttyUSB0".into() });
        assert_eq!((c.run.mode, &c.devices.emg), (crate::Mode::Realtime, &EmgBackend::Sim));
        let c = Config::load(Some(&dir.join("myo.toml")), &["devices.emg=myo:/dev/ttyACM1".into()]).unwrap();
        assert_eq!(c.devices.emg, EmgBackend::Myo { path: "/dev/ttyACM1".into() });
        assert_eq!((c.run.mode, &c.devices.arm), (crate::Mode::Realtime, &ArmBackend::Sim));
        assert_eq!(c.emg.s_max, 0.5);
    }

    #[test]
    fn bluetooth_addresses_parse_most_significant_first() {
        assert_eq!(
            parse_bluetooth_address("d4:f5:13:7a:2b:01").unwrap(),
            [0xd4, 0xf5, 0x13, 0x7a, 0x2b, 0x01]
        );
        assert!(parse_bluetooth_address("d4:f5:13:7a:2b:1").is_err());
        assert!(parse_bluetooth_address("d4:f5:13:7a:2b:zz").is_err());
    }
}
