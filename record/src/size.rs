//! How large a run's recording grows: per tick, the CDR bytes of each topic's messages and what
//! each message costs in its chunk; per second, the roles' status and health. A run checks its
//! folder's free space against it before it starts.

use super::schema::Recordable;
use super::standard::encode_joint_state;
use super::writer::MESSAGE_OVERHEAD;
use acrl_shared::messages::{Action, EmgSample, Features, HumanFeedback, JointState, Reward, RoleStatus};
use acrl_shared::services::Role;
use acrl_shared::{Config, HumanSource, Mode};

/// The slowest lockstep pace a run is sized for, steps a second: the status lines of a slower
/// run take more room per tick.
const SLOWEST_LOCKSTEP: f64 = 2_000.0;

/// Status messages a second of each role (progress at most every 100 ms, and its changes).
const STATUS_PER_SECOND: f64 = 12.0;

/// A `/diagnostics` message (every role's health, once a second) and the `/rosout` lines of a
/// second, bytes: measured on the one-joint default, rounded up.
const HEALTH_BYTES_PER_SECOND: f64 = 4_096.0;

/// What chunk headers, message indexes and the summary's chunk indexes add, as a fraction.
const CHUNK_OVERHEAD: f64 = 0.05;

/// The bytes of a message in a chunk whose CDR encoding `encode` appends.
fn message_bytes(encode: impl FnOnce(&mut Vec<u8>)) -> f64 {
    let mut cdr = Vec::new();
    encode(&mut cdr);
    (cdr.len() as u64 + MESSAGE_OVERHEAD) as f64
}

fn payload_bytes<T: Recordable + Default>() -> f64 {
    message_bytes(|out| T::default().encode_cdr(out))
}

/// The bytes a tick adds to the recording of a run under `cfg`: a joint state (and its
/// standard `/joint_states` copy), the features, reward and action, the tick's EMG samples and,
/// with a teacher, a mark and a press.
pub fn bytes_per_tick(cfg: &Config) -> f64 {
    let emg_per_tick = (cfg.emg.sample_rate_hz / cfg.run.rate_hz).ceil();
    let feedback_per_tick = if cfg.run.human == HumanSource::None { 0.0 } else { 2.0 };
    let names: Vec<String> = cfg.joints().iter().map(|j| j.name.clone()).collect();
    let zeros = vec![0.0; names.len()];
    let joint_states = message_bytes(|out| encode_joint_state(out, 0, &names, &zeros, &zeros));
    payload_bytes::<JointState>()
        + joint_states
        + payload_bytes::<Features>()
        + payload_bytes::<Reward>()
        + payload_bytes::<Action>()
        + emg_per_tick * payload_bytes::<EmgSample>()
        + feedback_per_tick * payload_bytes::<HumanFeedback>()
}

/// The bytes a second of the run adds whatever its ticks: the roles' status and health.
fn bytes_per_second() -> f64 {
    Role::ALL.len() as f64 * STATUS_PER_SECOND * payload_bytes::<RoleStatus>() + HEALTH_BYTES_PER_SECOND
}

/// An estimate of the recording of `cfg.run.steps` ticks, bytes: an upper bound for a run at
/// least [`SLOWEST_LOCKSTEP`] steps a second fast (or a realtime one), with uncompressed chunks.
pub fn estimate(cfg: &Config) -> u64 {
    let steps = cfg.run.steps as f64;
    let seconds = match cfg.run.mode {
        Mode::Realtime => steps / cfg.run.rate_hz,
        Mode::Lockstep => steps / SLOWEST_LOCKSTEP,
    };
    ((steps * bytes_per_tick(cfg) + seconds * bytes_per_second()) * (1.0 + CHUNK_OVERHEAD)).ceil() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_of_the_default_run_takes_about_two_kilobytes() {
        let cfg = Config::paper();
        let tick = bytes_per_tick(&cfg);
        // Seven EMG samples of 13 doubles make most of it.
        assert!((1_700.0..2_300.0).contains(&tick), "{tick} bytes a tick");
        let mut none = cfg.clone();
        none.run.human = HumanSource::None;
        assert!(bytes_per_tick(&none) < tick);
        let forty = estimate(&cfg);
        assert!((70 << 20..100 << 20).contains(&forty), "{forty} bytes for 40,000 ticks");
        let mut realtime = cfg.clone();
        realtime.run.mode = Mode::Realtime;
        assert!(estimate(&realtime) > forty, "a realtime run lasts longer and reports more status");
    }
}
