//! The IPC floor: a bare iceoryx2 event chain with the pipeline's hop count. Its processes
//! pass one sample around a ring (with the same payload types, services and wake-ups the
//! pipeline uses) and do nothing else, so the ring's round trips per second are what the
//! pipeline's lockstep loop could at best reach on this machine.
//!
//! A lockstep tick goes through four processes, one after another on the tick's CPU: the arm
//! wakes features and reward, and the learner, woken by the features, takes the reward that is
//! already there and wakes the arm. [`Path::Tick`] is that chain, arm -> features -> reward ->
//! learner -> arm (4 hops, the one the pipeline is compared with); [`Path::Longest`] leaves out
//! the reward, the longest path of the tick's data (3 hops).
//!
//! [`measure_with`] runs the members with real-time settings (they read them from [`RT_ENV`],
//! as the hidden `bench-ring` command has no flag for them), so that what SCHED_FIFO and CPU
//! pinning do to this machine's wake-ups is measured beside the default in the same run.

use crate::pipeline::ipc::{self, Ipc, IpcError, LOOP_BUFFER};
use crate::pipeline::runtime::RoleError;
use crate::pipeline::runtime::wait::{wait_once, waitset};
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Action, Features, Header, JointState, Reward};
use acrl_shared::realtime::RealtimeParams;
use acrl_shared::services::Role;
use acrl_shared::services::Topic;
use iceoryx2::waitset::WaitSetAttachmentError;
use std::process::{Command, ExitStatus, Stdio};

/// Why a ring member, or the ring's measurement, failed.
#[derive(Debug, thiserror::Error)]
pub enum RingError {
    /// A hop count that none of the tick's paths has.
    #[error("a ring has 3 or 4 hops, not {0}")]
    Hops(usize),
    /// A member index past the path's members.
    #[error("ring index out of range")]
    Index(usize),
    /// The real-time settings in [`RT_ENV`] do not parse.
    #[error("{}={text}: {source}", RT_ENV)]
    Settings { text: String, source: serde_json::Error },
    /// A service of the ring could not be opened, sent on or received from.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The member's WaitSet could not be made or waited on.
    #[error(transparent)]
    Wait(#[from] RoleError),
    /// The member's inbox could not be attached to its WaitSet.
    #[error("{0:?}")]
    Attach(#[source] WaitSetAttachmentError),
    /// A stop request came before the last round.
    #[error("interrupted")]
    Interrupted,
    /// Two neighbours on the path between which the pipeline sends nothing.
    #[error("no ring hop from {} to {}", from.name(), to.name())]
    NoHop { from: Topic, to: Topic },
    /// The real-time settings could not be encoded for the members.
    #[error("cannot pass the ring's settings: {0}")]
    PassSettings(#[source] serde_json::Error),
    /// This executable, which the members run, cannot be found.
    #[error("{0}")]
    Exe(#[source] std::io::Error),
    /// A member process could not be started.
    #[error("cannot start a ring member: {0}")]
    Start(#[source] std::io::Error),
    /// Member 0's output could not be read.
    #[error("{0}")]
    Output(#[source] std::io::Error),
    /// Member 0 ended without printing its figures.
    #[error("the ring reported nothing ({0})")]
    NoFigures(ExitStatus),
}

/// Which of the tick's paths a ring follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// Every process a lockstep tick goes through: arm, features, reward, learner (4 hops).
    Tick,
    /// The longest path of the tick's data: arm, features, learner (3 hops).
    Longest,
}

impl Path {
    /// The members, in the order the sample travels; each runs under its role's settings.
    pub fn members(self) -> &'static [Role] {
        match self {
            Path::Tick => &[Role::Arm, Role::Features, Role::Reward, Role::Learner],
            Path::Longest => &[Role::Arm, Role::Features, Role::Learner],
        }
    }

    /// The number of hops of a round trip.
    pub fn hops(self) -> usize {
        self.members().len()
    }

    /// The path with `hops` hops.
    pub fn with_hops(hops: usize) -> Result<Self, RingError> {
        [Path::Tick, Path::Longest].into_iter().find(|p| p.hops() == hops).ok_or(RingError::Hops(hops))
    }
}

/// What `role` sends in the pipeline.
fn output(role: Role) -> Topic {
    match role {
        Role::Arm => Topic::JointState,
        Role::Features => Topic::Features,
        Role::Reward => Topic::Reward,
        _ => Topic::Action,
    }
}

/// The environment variable that gives ring members real-time settings, a [`RealtimeParams`] as
/// JSON of which each member applies its role's; unset, they keep what they inherit.
pub const RT_ENV: &str = "ACRL_BENCH_RING_RT";

/// Runs member `index` of ring `ring` for `rounds` round trips. Member 0 starts each round and
/// measures it; it prints `rounds_per_second p50_ns p99_ns` when done.
pub fn member(ring: &str, path: Path, index: usize, rounds: u64) -> Result<(), RingError> {
    ipc::init_logging();
    let members = path.members();
    let role = *members.get(index).ok_or(RingError::Index(index))?;
    if let Ok(text) = std::env::var(RT_ENV) {
        let params: RealtimeParams =
            serde_json::from_str(&text).map_err(|source| RingError::Settings { text, source })?;
        crate::pipeline::rt::apply(&format!("bench-ring-{index}"), &params.for_role(role));
    }
    let ipc = Ipc::new(ring, role.name())?;
    let ws = waitset()?;
    match index {
        0 => {
            let out = ipc.outbox::<JointState>(Topic::JointState)?;
            let inbox = ipc.inbox::<Action>(Topic::Action, LOOP_BUFFER)?;
            let _g = ws.attach_notification(inbox.listener()).map_err(RingError::Attach)?;
            // Round 0 waits for the other members to connect: its sample is offered again
            // until it comes back. Then `rounds` timed round trips.
            let mut rtt = LatencyHistogram::new("ring_round_trip");
            let mut t_start = 0;
            for k in 0..rounds + 1 {
                if k == 1 {
                    t_start = now_ns();
                }
                let t0 = now_ns();
                out.send(JointState { header: Header::new(k, t0, t0), ..Default::default() })?;
                loop {
                    let mut back = false;
                    while let Some(a) = inbox.receive()? {
                        back |= a.header.seq == k;
                    }
                    if back {
                        break;
                    }
                    let timeout = (k == 0).then_some(std::time::Duration::from_millis(20));
                    if wait_once(&ws, &[inbox.listener()], timeout)? {
                        return Err(RingError::Interrupted);
                    }
                    if k == 0 {
                        out.send(JointState {
                            header: Header { seq: 0, ..Default::default() },
                            ..Default::default()
                        })?;
                    }
                }
                if k > 0 {
                    rtt.record(now_ns() - t0);
                }
            }
            let secs = (now_ns() - t_start) as f64 / 1e9;
            let s = rtt.summary();
            println!("{} {} {}", rounds as f64 / secs, s.p50, s.p99);
        }
        _ => {
            let (from, to) = (output(members[index - 1]), output(role));
            match (from, to) {
                (Topic::JointState, Topic::Features) => {
                    forward::<JointState, Features>(&ipc, &ws, from, to, rounds)?
                }
                (Topic::Features, Topic::Reward) => forward::<Features, Reward>(&ipc, &ws, from, to, rounds)?,
                (Topic::Features, Topic::Action) => forward::<Features, Action>(&ipc, &ws, from, to, rounds)?,
                (Topic::Reward, Topic::Action) => forward::<Reward, Action>(&ipc, &ws, from, to, rounds)?,
                _ => return Err(RingError::NoHop { from, to }),
            }
        }
    }
    Ok(())
}

/// Receives on `from` and sends the same sequence number on `to`, until the last round.
fn forward<I, O>(
    ipc: &Ipc,
    ws: &iceoryx2::prelude::WaitSet<ipc::Svc>,
    from: Topic,
    to: Topic,
    rounds: u64,
) -> Result<(), RingError>
where
    I: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + HasHeader + 'static,
    O: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + Default + HasHeader + 'static,
{
    let inbox = ipc.inbox::<I>(from, LOOP_BUFFER)?;
    let out = ipc.outbox::<O>(to)?;
    let _g = ws.attach_notification(inbox.listener()).map_err(RingError::Attach)?;
    loop {
        // Round 0 may come more than once (it is offered until everybody is connected), and
        // the next member may connect late: offer what was sent again while waiting for it.
        let timeout = Some(std::time::Duration::from_millis(20));
        if wait_once(ws, &[inbox.listener()], timeout)? {
            return Err(RingError::Interrupted);
        }
        while let Some(sample) = inbox.receive()? {
            let mut o = O::default();
            *o.header_mut() = Header { t_pub_ns: now_ns(), ..*sample.header() };
            out.send(o)?;
            if sample.header().seq == rounds {
                return Ok(());
            }
        }
    }
}

/// The payloads' common header.
pub trait HasHeader {
    /// The header.
    fn header(&self) -> &Header;
    /// The header, to change.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! has_header {
    ($($t:ty),*) => {$(
        impl HasHeader for $t {
            fn header(&self) -> &Header { &self.header }
            fn header_mut(&mut self) -> &mut Header { &mut self.header }
        }
    )*};
}
has_header!(JointState, Features, Reward, Action);

/// One measurement of the ring: round trips per second, p50 and p99 of a round trip (ns).
#[derive(Debug, Clone, Copy)]
pub struct RingFigures {
    /// Round trips per second.
    pub rounds_per_second: f64,
    /// Median round trip, ns.
    pub p50_ns: u64,
    /// 99th percentile round trip, ns.
    pub p99_ns: u64,
}

/// Starts the ring processes of `path` from this executable, each under its role's settings of
/// `params` if given, and returns member 0's figures.
pub fn measure_with(
    path: Path,
    rounds: u64,
    params: Option<&RealtimeParams>,
) -> Result<RingFigures, RingError> {
    let env = params.map(serde_json::to_string).transpose().map_err(RingError::PassSettings)?;
    static RINGS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    ipc::init_logging();
    let exe = std::env::current_exe().map_err(RingError::Exe)?;
    let n = RINGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let ring = format!("bench-ring-{}-{n}", std::process::id());
    let spawn = |i: usize| {
        let mut cmd = Command::new(&exe);
        match &env {
            Some(json) => cmd.env(RT_ENV, json),
            None => cmd.env_remove(RT_ENV),
        };
        let (hops, i, rounds) = (path.hops().to_string(), i.to_string(), rounds.to_string());
        cmd.args(["bench-ring", "--ring", &ring, "--hops", &hops, "--index", &i, "--rounds", &rounds])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(RingError::Start)
    };
    let mut others = (1..path.hops()).rev().map(spawn).collect::<Result<Vec<_>, _>>()?;
    let first = spawn(0)?.wait_with_output().map_err(RingError::Output)?;
    for o in &mut others {
        let _ = o.wait();
    }
    ipc::cleanup_dead_nodes();
    ipc::remove_idle_iceoryx2_files();
    let text = String::from_utf8_lossy(&first.stdout);
    let v: Vec<f64> = text.split_whitespace().filter_map(|x| x.parse().ok()).collect();
    match v[..] {
        [rps, p50, p99] => Ok(RingFigures { rounds_per_second: rps, p50_ns: p50 as u64, p99_ns: p99 as u64 }),
        _ => Err(RingError::NoFigures(first.status)),
    }
}
