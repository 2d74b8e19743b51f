//! Real-time setup of a role process: applies its [`RoleRealtime`] settings (scheduling policy
//! and priority of the calling thread, CPU affinity, `mlockall`, pre-faulting, and a wake-up
//! latency request that keeps every CPU out of slow idle states while the process lives) as far
//! as the system grants them, warns once per refusal, and returns what was obtained, for the role's
//! results and the run's summary.
//!
//! Nothing here runs on the hot path: a role calls [`apply`] once, before its loop. Every system
//! call goes through the [`Os`] trait so that the tests can refuse each request on purpose.

use acrl_shared::realtime::{Policy, RoleRealtime};
use serde::{Deserialize, Serialize};
use std::io;

/// Stack touched by the pre-fault, bytes: the deepest the loop's call chain goes is a few
/// KiB; this covers it many times over and stays far inside the 2 MiB a thread gets at least.
const STACK_PREFAULT: usize = 256 * 1024;
/// Heap reserve faulted in and handed back to the allocator, bytes: more than every buffer a
/// role allocates after start-up.
const HEAP_PREFAULT: usize = 4 * 1024 * 1024;
/// The smallest page size the pre-fault assumes (touching one byte per this many).
const PAGE: usize = 4096;
/// CAP_IPC_LOCK's bit in `CapEff` (linux/capability.h).
const CAP_IPC_LOCK: u32 = 14;
/// The CPU wake-up latency request of Linux PM QoS: the bound in force is the smallest one
/// written by a process that holds the file open, so it ends with the process, crash or not.
const PM_QOS: &str = "/dev/cpu_dma_latency";

/// The open PM QoS request of this process (see [`Os::hold_wakeup_latency`]).
static WAKEUP_LATENCY: std::sync::Mutex<Option<std::fs::File>> = std::sync::Mutex::new(None);

/// What a role obtained of its real-time settings, read back from the system after applying
/// them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtObtained {
    /// The role.
    pub role: String,
    /// What the configuration asked for.
    pub requested: RoleRealtime,
    /// The calling thread's policy now: `other`, `fifo`, `rr` (or `batch`, `idle`, `deadline`
    /// if something else set one).
    pub policy: String,
    /// The real-time priority under `fifo`/`rr`, the nice value under the others.
    pub priority: i32,
    /// The CPUs the thread may run on now.
    pub cpus: Vec<usize>,
    /// `none`, `current` (the pages mapped now) or `current+future` (every page, now and
    /// later).
    pub mlockall: String,
    /// Memory locked after the call, KiB (`VmLck`).
    pub locked_kib: u64,
    /// Memory touched by the pre-fault (stack and heap reserve), KiB; 0 if not asked.
    pub prefaulted_kib: u64,
    /// The wake-up latency bound this process holds for every CPU, microseconds.
    #[serde(default)]
    pub wakeup_latency_us: Option<u32>,
    /// One line per request the system refused or that was cut short, as printed.
    pub refused: Vec<String>,
}

impl RtObtained {
    /// Whether everything asked for was obtained.
    pub fn complete(&self) -> bool {
        self.refused.is_empty()
    }
}

/// The scheduling state of the calling thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sched {
    /// The policy's name (see [`RtObtained::policy`]).
    pub policy: &'static str,
    /// The real-time priority (real-time policies) or the nice value (the others).
    pub priority: i32,
}

/// The system calls [`apply`] makes, so that the tests can refuse them.
pub trait Os {
    /// The calling thread's policy and priority.
    fn sched(&self) -> io::Result<Sched>;
    /// Sets a real-time policy (`fifo` or `rr`) with `priority` on the calling thread.
    fn set_realtime(&mut self, policy: Policy, priority: i32) -> io::Result<()>;
    /// Sets SCHED_OTHER on the calling thread (from a real-time policy).
    fn set_other(&mut self) -> io::Result<()>;
    /// Sets the calling thread's nice value.
    fn set_nice(&mut self, nice: i32) -> io::Result<()>;
    /// The CPUs the calling thread may run on.
    fn cpus(&self) -> io::Result<Vec<usize>>;
    /// Restricts the calling thread to `cpus`.
    fn set_cpus(&mut self, cpus: &[usize]) -> io::Result<()>;
    /// RLIMIT_MEMLOCK in bytes; `None` if unlimited.
    fn memlock_limit(&self) -> Option<u64>;
    /// Whether the process holds CAP_IPC_LOCK (no lock limit applies then).
    fn can_lock_any(&self) -> bool;
    /// The process's mapped memory (`VmSize`), KiB.
    fn mapped_kib(&self) -> u64;
    /// `mlockall(MCL_CURRENT)`, with `MCL_FUTURE` if `future`.
    fn mlockall(&mut self, future: bool) -> io::Result<()>;
    /// The process's locked memory (`VmLck`), KiB.
    fn locked_kib(&self) -> u64;
    /// Holds, for the rest of the process's life, a PM QoS request that no CPU enters an idle
    /// state slower than `us` microseconds to wake from.
    fn hold_wakeup_latency(&mut self, us: u32) -> io::Result<()>;
}

/// The real system (Linux).
pub struct System;

impl Os for System {
    fn sched(&self) -> io::Result<Sched> {
        use thread_priority::{
            NormalThreadSchedulePolicy as N, RealtimeThreadSchedulePolicy as R, ThreadSchedulePolicy as P,
        };
        let (policy, params) =
            thread_priority::thread_schedule_policy_param(thread_priority::thread_native_id())
                .map_err(tp_error)?;
        let name = match policy {
            P::Normal(N::Other) => "other",
            P::Normal(N::Batch) => "batch",
            P::Normal(N::Idle) => "idle",
            P::Realtime(R::Fifo) => "fifo",
            P::Realtime(R::RoundRobin) => "rr",
            P::Realtime(R::Deadline) => "deadline",
        };
        let priority = if matches!(policy, P::Realtime(_)) {
            params.sched_priority
        } else {
            rustix::process::getpriority_process(None)?
        };
        Ok(Sched { policy: name, priority })
    }

    fn set_realtime(&mut self, policy: Policy, priority: i32) -> io::Result<()> {
        use thread_priority::{RealtimeThreadSchedulePolicy as R, ThreadPriority, ThreadSchedulePolicy as P};
        let policy = match policy {
            Policy::Rr => P::Realtime(R::RoundRobin),
            _ => P::Realtime(R::Fifo),
        };
        let value = u8::try_from(priority)
            .ok()
            .and_then(|p| p.try_into().ok())
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "priority out of range"))?;
        thread_priority::set_thread_priority_and_policy(
            thread_priority::thread_native_id(),
            ThreadPriority::Crossplatform(value),
            policy,
        )
        .map_err(tp_error)
    }

    fn set_other(&mut self) -> io::Result<()> {
        use thread_priority::{NormalThreadSchedulePolicy as N, ThreadPriority, ThreadSchedulePolicy as P};
        // The crate also sets a nice value, mapped from its 0..=99 scale; 48 maps to nice 0,
        // and `apply` sets the nice value asked for right after.
        let zero = 48u8.try_into().map_err(|e: String| io::Error::other(e))?;
        thread_priority::set_thread_priority_and_policy(
            thread_priority::thread_native_id(),
            ThreadPriority::Crossplatform(zero),
            P::Normal(N::Other),
        )
        .map_err(tp_error)
    }

    fn set_nice(&mut self, nice: i32) -> io::Result<()> {
        // PRIO_PROCESS with no pid is the calling thread on Linux.
        Ok(rustix::process::setpriority_process(None, nice)?)
    }

    fn cpus(&self) -> io::Result<Vec<usize>> {
        let set = rustix::thread::sched_getaffinity(None)?;
        Ok((0..rustix::thread::CpuSet::MAX_CPU).filter(|&c| set.is_set(c)).collect())
    }

    fn set_cpus(&mut self, cpus: &[usize]) -> io::Result<()> {
        let mut set = rustix::thread::CpuSet::new();
        for &c in cpus.iter().filter(|&&c| c < rustix::thread::CpuSet::MAX_CPU) {
            set.set(c);
        }
        Ok(rustix::thread::sched_setaffinity(None, &set)?)
    }

    fn memlock_limit(&self) -> Option<u64> {
        rustix::process::getrlimit(rustix::process::Resource::Memlock).current
    }

    fn can_lock_any(&self) -> bool {
        let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        status
            .lines()
            .find_map(|l| l.strip_prefix("CapEff:"))
            .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
            .is_some_and(|caps| caps & (1 << CAP_IPC_LOCK) != 0)
    }

    fn mapped_kib(&self) -> u64 {
        acrl_shared::process::status_kib("VmSize").unwrap_or(0)
    }

    fn mlockall(&mut self, future: bool) -> io::Result<()> {
        use rustix::mm::MlockAllFlags;
        let flags =
            if future { MlockAllFlags::CURRENT | MlockAllFlags::FUTURE } else { MlockAllFlags::CURRENT };
        Ok(rustix::mm::mlockall(flags)?)
    }

    fn locked_kib(&self) -> u64 {
        acrl_shared::process::locked_kib()
    }

    fn hold_wakeup_latency(&mut self, us: u32) -> io::Result<()> {
        use std::io::Write;
        let mut file = std::fs::OpenOptions::new().write(true).open(PM_QOS)?;
        // The request is a binary s32; it stays in force while the file is open.
        file.write_all(&i32::try_from(us).unwrap_or(i32::MAX).to_ne_bytes())?;
        *WAKEUP_LATENCY.lock().unwrap_or_else(|p| p.into_inner()) = Some(file);
        Ok(())
    }
}

/// A thread-priority error as an io::Error (its OS variant carries an errno).
fn tp_error(e: thread_priority::Error) -> io::Error {
    match e {
        thread_priority::Error::OS(code) => io::Error::from_raw_os_error(code),
        other => io::Error::other(other.to_string()),
    }
}

/// Applies `settings` to the calling thread and process of role `role` as far as the system
/// allows, logs one warning per refusal, and returns what was obtained.
///
/// Call it once from the role's main thread before its loop and before it starts threads
/// (threads inherit the policy and the affinity); `mlockall(MCL_FUTURE)` also locks what is
/// mapped after the call.
pub fn apply(role: &str, settings: &RoleRealtime) -> RtObtained {
    // The log line names the role already.
    let named = format!("acrl {role}: ");
    apply_with(&mut System, role, settings, &mut |line| {
        tracing::warn!("{}", line.strip_prefix(&named).unwrap_or(line))
    })
}

/// Takes the calling thread back to the kernel's scheduling (SCHED_OTHER, nice 0) once the
/// role's loop is over: what a role does at its end (its results, the clean-up of a run whose
/// supervisor died) is file work, and a SCHED_FIFO thread pinned to a CPU must not hold off the
/// kernel workers on that CPU that such work waits for.
pub fn leave() {
    let mut os = System;
    let _ = os.set_other();
    let _ = os.set_nice(0);
}

/// [`apply`] against any [`Os`], handing each warning line to `warn`.
pub fn apply_with(
    os: &mut dyn Os,
    role: &str,
    settings: &RoleRealtime,
    warn: &mut dyn FnMut(&str),
) -> RtObtained {
    let mut refused = Vec::new();
    let mut refuse = |what: String| {
        let line = format!("acrl {role}: real-time: {what}");
        warn(&line);
        refused.push(line);
    };

    // Affinity first: a thread that becomes SCHED_FIFO should already be where it will run.
    if !settings.cpus.is_empty() {
        let want = sorted(&settings.cpus);
        match os.set_cpus(&want) {
            Err(e) => {
                let have = os.cpus().map(|c| cpu_list(&c)).unwrap_or_else(|_| "?".into());
                refuse(format!("pinning to CPUs {} refused: {e}; running on CPUs {have}", cpu_list(&want)));
            }
            Ok(()) => {
                if let Ok(got) = os.cpus()
                    && got != want
                {
                    refuse(format!(
                        "pinning to CPUs {} gave CPUs {} (the others are offline or outside this cgroup)",
                        cpu_list(&want),
                        cpu_list(&got)
                    ));
                }
            }
        }
    }

    let before = os.sched().ok();
    if settings.policy.is_realtime() {
        if let Err(e) = os.set_realtime(settings.policy, settings.priority) {
            let hint = if e.raw_os_error() == Some(1) {
                format!(" (needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {})", settings.priority)
            } else {
                String::new()
            };
            let now = before.map_or_else(|| "unknown".into(), describe);
            refuse(format!(
                "{} priority {} refused: {e}{hint}; running under {now}",
                sched_name(settings.policy),
                settings.priority
            ));
        }
    } else {
        if before.is_some_and(|s| s.policy != "other")
            && let Err(e) = os.set_other()
        {
            let now = before.map_or_else(|| "unknown".into(), describe);
            refuse(format!("SCHED_OTHER refused: {e}; running under {now}"));
        }
        let nice = os.sched().ok().filter(|s| s.policy == "other").map(|s| s.priority);
        if nice.is_some_and(|n| n != settings.priority)
            && let Err(e) = os.set_nice(settings.priority)
        {
            let hint = if settings.priority < nice.unwrap_or(0) {
                " (a lower nice value needs CAP_SYS_NICE or RLIMIT_NICE)"
            } else {
                ""
            };
            refuse(format!(
                "nice {} refused: {e}{hint}; running at nice {}",
                settings.priority,
                nice.unwrap_or(0)
            ));
        }
    }

    let mut mlock = "none";
    if settings.mlockall {
        let mapped = os.mapped_kib();
        let limit = if os.can_lock_any() { None } else { os.memlock_limit() };
        // Past the limit, MCL_FUTURE makes later mappings (a new service, a grown heap) fail,
        // which would crash the role mid-run; lock only what fits, with room to spare.
        match limit {
            None => match os.mlockall(true) {
                Ok(()) => mlock = "current+future",
                Err(e) => refuse(format!("mlockall refused: {e}; memory stays unlocked")),
            },
            Some(bytes) if mapped * 1024 * 2 <= bytes => match os.mlockall(false) {
                Ok(()) => {
                    mlock = "current";
                    refuse(format!(
                        "mlockall limited to the pages mapped now: RLIMIT_MEMLOCK is {} KiB without \
                         CAP_IPC_LOCK, too little to lock future mappings safely",
                        bytes / 1024
                    ));
                }
                Err(e) => refuse(format!("mlockall refused: {e}; memory stays unlocked")),
            },
            Some(bytes) => refuse(format!(
                "mlockall skipped: this process maps {mapped} KiB and RLIMIT_MEMLOCK allows {} KiB \
                 without CAP_IPC_LOCK (`ulimit -l unlimited` or CAP_IPC_LOCK lift it); memory stays unlocked",
                bytes / 1024
            )),
        }
    }

    let prefaulted_kib = if settings.prefault { prefault() / 1024 } else { 0 };

    let mut wakeup_latency_us = None;
    if let Some(us) = settings.wakeup_latency_us.us() {
        match os.hold_wakeup_latency(us) {
            Ok(()) => wakeup_latency_us = Some(us),
            Err(e) => {
                let hint =
                    if e.raw_os_error().is_some_and(|c| c == 1 || c == 13) { " (needs root)" } else { "" };
                refuse(format!(
                    "holding CPU wake-ups to {us} us refused: {PM_QOS}: {e}{hint}; idle CPUs may halt between ticks"
                ));
            }
        }
    }

    let now = os.sched().ok();
    RtObtained {
        role: role.to_string(),
        requested: settings.clone(),
        policy: now.map_or("unknown", |s| s.policy).to_string(),
        priority: now.map_or(0, |s| s.priority),
        cpus: os.cpus().unwrap_or_default(),
        mlockall: mlock.to_string(),
        locked_kib: os.locked_kib(),
        prefaulted_kib: prefaulted_kib as u64,
        wakeup_latency_us,
        refused,
    }
}

/// Touches a stack reserve and a heap reserve, so that their first use in the loop does not
/// page-fault; returns the bytes touched.
///
/// The heap reserve stays with the process because of glibc's documented dynamic threshold:
/// freeing a block that was mapped on its own raises the mmap threshold to its size and the
/// trim threshold to twice that, so the next block of nearly that size comes from the heap and
/// is kept there (free, faulted in) when released. Elsewhere it is merely returned.
pub fn prefault() -> usize {
    let stack = touch_stack();
    let mut block = vec![0u8; HEAP_PREFAULT];
    touch(&mut block);
    drop(block);
    let mut block = vec![0u8; HEAP_PREFAULT - 16 * PAGE];
    touch(&mut block);
    let heap = block.len();
    drop(block);
    stack + heap
}

#[inline(never)]
fn touch_stack() -> usize {
    let mut buf = [0u8; STACK_PREFAULT];
    touch(&mut buf);
    std::hint::black_box(&buf);
    STACK_PREFAULT
}

/// Writes one byte per page, through `black_box` so the writes are not optimised away.
fn touch(buf: &mut [u8]) {
    for i in (0..buf.len()).step_by(PAGE) {
        buf[i] = 1;
        std::hint::black_box(&mut buf[i]);
    }
}

fn sorted(cpus: &[usize]) -> Vec<usize> {
    let mut v = cpus.to_vec();
    v.sort_unstable();
    v.dedup();
    v
}

/// `0-3,6` style.
fn cpu_list(cpus: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < cpus.len() {
        let mut j = i;
        while j + 1 < cpus.len() && cpus[j + 1] == cpus[j] + 1 {
            j += 1;
        }
        out.push(if j > i { format!("{}-{}", cpus[i], cpus[j]) } else { cpus[i].to_string() });
        i = j + 1;
    }
    if out.is_empty() { "none".into() } else { out.join(",") }
}

fn sched_name(p: Policy) -> &'static str {
    match p {
        Policy::Other => "SCHED_OTHER",
        Policy::Fifo => "SCHED_FIFO",
        Policy::Rr => "SCHED_RR",
    }
}

fn describe(s: Sched) -> String {
    match s.policy {
        "fifo" | "rr" => format!("SCHED_{} priority {}", s.policy.to_uppercase(), s.priority),
        p => format!("SCHED_{} nice {}", p.to_uppercase(), s.priority),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_shared::realtime::WakeupLatency;

    /// A system that grants or refuses each request as told.
    struct Fake {
        sched: Sched,
        cpus: Vec<usize>,
        online: Vec<usize>,
        refuse_rt: Option<i32>,
        refuse_nice: Option<i32>,
        limit: Option<u64>,
        cap_ipc_lock: bool,
        mapped_kib: u64,
        locked: u64,
        mlock_calls: Vec<bool>,
        refuse_pm_qos: Option<i32>,
        wakeup_latency: Option<u32>,
    }

    impl Fake {
        fn root() -> Self {
            Fake {
                sched: Sched { policy: "other", priority: 0 },
                cpus: vec![0, 1],
                online: vec![0, 1],
                refuse_rt: None,
                refuse_nice: None,
                limit: Some(8 << 20),
                cap_ipc_lock: true,
                mapped_kib: 40_000,
                locked: 0,
                mlock_calls: Vec::new(),
                refuse_pm_qos: None,
                wakeup_latency: None,
            }
        }

        /// An unprivileged user: no CAP_SYS_NICE, no CAP_IPC_LOCK, RLIMIT_MEMLOCK 8 MiB.
        fn nobody() -> Self {
            Fake {
                refuse_rt: Some(1),
                refuse_nice: Some(13),
                cap_ipc_lock: false,
                refuse_pm_qos: Some(13),
                ..Fake::root()
            }
        }
    }

    impl Os for Fake {
        fn sched(&self) -> io::Result<Sched> {
            Ok(self.sched)
        }
        fn set_realtime(&mut self, policy: Policy, priority: i32) -> io::Result<()> {
            if let Some(e) = self.refuse_rt {
                return Err(io::Error::from_raw_os_error(e));
            }
            self.sched = Sched { policy: policy.name(), priority };
            Ok(())
        }
        fn set_other(&mut self) -> io::Result<()> {
            self.sched = Sched { policy: "other", priority: 0 };
            Ok(())
        }
        fn set_nice(&mut self, nice: i32) -> io::Result<()> {
            if let Some(e) = self.refuse_nice.filter(|_| nice < self.sched.priority) {
                return Err(io::Error::from_raw_os_error(e));
            }
            self.sched.priority = nice;
            Ok(())
        }
        fn cpus(&self) -> io::Result<Vec<usize>> {
            Ok(self.cpus.clone())
        }
        fn set_cpus(&mut self, cpus: &[usize]) -> io::Result<()> {
            let got: Vec<usize> = cpus.iter().copied().filter(|c| self.online.contains(c)).collect();
            if got.is_empty() {
                return Err(io::Error::from_raw_os_error(22));
            }
            self.cpus = got;
            Ok(())
        }
        fn memlock_limit(&self) -> Option<u64> {
            self.limit
        }
        fn can_lock_any(&self) -> bool {
            self.cap_ipc_lock
        }
        fn mapped_kib(&self) -> u64 {
            self.mapped_kib
        }
        fn mlockall(&mut self, future: bool) -> io::Result<()> {
            self.mlock_calls.push(future);
            self.locked = self.mapped_kib;
            Ok(())
        }
        fn locked_kib(&self) -> u64 {
            self.locked
        }
        fn hold_wakeup_latency(&mut self, us: u32) -> io::Result<()> {
            if let Some(e) = self.refuse_pm_qos {
                return Err(io::Error::from_raw_os_error(e));
            }
            self.wakeup_latency = Some(us);
            Ok(())
        }
    }

    fn rt(policy: Policy, priority: i32, cpus: &[usize], mlockall: bool) -> RoleRealtime {
        RoleRealtime { policy, priority, cpus: cpus.to_vec(), mlockall, ..RoleRealtime::default() }
    }

    fn run(os: &mut Fake, s: &RoleRealtime) -> (RtObtained, Vec<String>) {
        let mut printed = Vec::new();
        let got = apply_with(os, "arm", s, &mut |l| printed.push(l.to_string()));
        (got, printed)
    }

    #[test]
    fn granted_requests_are_read_back() {
        let mut os = Fake::root();
        let (got, printed) = run(&mut os, &rt(Policy::Fifo, 80, &[1], true));
        assert!(printed.is_empty(), "{printed:?}");
        assert!(got.complete());
        assert_eq!((got.policy.as_str(), got.priority, got.cpus.as_slice()), ("fifo", 80, &[1][..]));
        assert_eq!((got.mlockall.as_str(), got.locked_kib), ("current+future", 40_000));
        assert_eq!(os.mlock_calls, [true]);
        assert_eq!(got.requested.priority, 80);
        let json = serde_json::to_value(&got).unwrap();
        assert_eq!(json["policy"], "fifo");
        assert_eq!(serde_json::from_value::<RtObtained>(json).unwrap(), got);
    }

    #[test]
    fn each_refusal_warns_once_and_the_role_carries_on() {
        let mut os = Fake::nobody();
        let (got, printed) = run(&mut os, &rt(Policy::Fifo, 80, &[1, 7], true));
        assert_eq!(printed, got.refused);
        assert_eq!(printed.len(), 3, "{printed:#?}");
        assert!(
            printed[0].starts_with("acrl arm: real-time: pinning to CPUs 1,7 gave CPUs 1"),
            "{}",
            printed[0]
        );
        assert!(printed[1].contains("SCHED_FIFO priority 80 refused"), "{}", printed[1]);
        assert!(printed[1].contains("CAP_SYS_NICE"), "{}", printed[1]);
        assert!(printed[1].ends_with("running under SCHED_OTHER nice 0"), "{}", printed[1]);
        // 40 MB mapped, 8 MiB allowed: not even tried, so nothing can fail later.
        assert!(printed[2].contains("mlockall skipped"), "{}", printed[2]);
        assert!(os.mlock_calls.is_empty());
        assert_eq!((got.policy.as_str(), got.priority, got.mlockall.as_str()), ("other", 0, "none"));
        assert_eq!(got.cpus, [1]);
    }

    #[test]
    fn the_wakeup_latency_is_held_or_its_refusal_said_once() {
        let s = RoleRealtime { wakeup_latency_us: WakeupLatency::Us(0), ..rt(Policy::Other, 0, &[], false) };
        let mut root = Fake::root();
        let (got, printed) = run(&mut root, &s);
        assert!(printed.is_empty(), "{printed:?}");
        assert_eq!((got.wakeup_latency_us, root.wakeup_latency), (Some(0), Some(0)));
        let mut nobody = Fake::nobody();
        let (got, printed) = run(&mut nobody, &s);
        assert_eq!(printed.len(), 1, "{printed:?}");
        assert!(printed[0].contains("holding CPU wake-ups to 0 us refused"), "{}", printed[0]);
        assert!(
            printed[0].contains("/dev/cpu_dma_latency") && printed[0].contains("needs root"),
            "{}",
            printed[0]
        );
        assert_eq!((got.wakeup_latency_us, nobody.wakeup_latency), (None, None));
        // Not asked: not touched.
        let mut root = Fake::root();
        let (got, _) = run(&mut root, &rt(Policy::Other, 0, &[], false));
        assert_eq!((got.wakeup_latency_us, root.wakeup_latency), (None, None));
    }

    #[test]
    fn a_small_process_locks_what_it_has_within_the_limit() {
        let mut os = Fake { mapped_kib: 1_000, ..Fake::nobody() };
        let (got, printed) = run(&mut os, &rt(Policy::Other, 0, &[], true));
        assert_eq!(os.mlock_calls, [false]);
        assert_eq!(got.mlockall, "current");
        assert_eq!(printed.len(), 1);
        assert!(printed[0].contains("RLIMIT_MEMLOCK is 8192 KiB"), "{}", printed[0]);
    }

    #[test]
    fn pinning_to_missing_cpus_is_refused_and_leaves_the_affinity() {
        let mut os = Fake::root();
        let (got, printed) = run(&mut os, &rt(Policy::Other, 0, &[5, 6], false));
        assert_eq!(printed.len(), 1);
        assert!(printed[0].contains("pinning to CPUs 5-6 refused"), "{}", printed[0]);
        assert!(printed[0].ends_with("running on CPUs 0-1"), "{}", printed[0]);
        assert_eq!(got.cpus, [0, 1]);
    }

    #[test]
    fn other_resets_a_realtime_policy_and_sets_the_nice_value() {
        let mut os = Fake { sched: Sched { policy: "fifo", priority: 50 }, ..Fake::root() };
        let (got, printed) = run(&mut os, &rt(Policy::Other, 5, &[], false));
        assert!(printed.is_empty(), "{printed:?}");
        assert_eq!((got.policy.as_str(), got.priority), ("other", 5));
        // A lower nice value without the capability is refused, once.
        let mut os = Fake { sched: Sched { policy: "other", priority: 10 }, ..Fake::nobody() };
        let (got, printed) = run(&mut os, &rt(Policy::Other, 0, &[], false));
        assert_eq!(printed.len(), 1);
        assert!(printed[0].contains("nice 0 refused"), "{}", printed[0]);
        assert_eq!(got.priority, 10);
    }

    #[test]
    fn the_real_system_reports_what_it_granted() {
        // In a thread of its own, so the test harness keeps its scheduling. Root gets FIFO;
        // an unprivileged user (e.g. under `setpriv --reuid=65534`) gets one warning instead.
        std::thread::spawn(|| {
            let mut printed = Vec::new();
            let s = RoleRealtime { prefault: true, ..rt(Policy::Fifo, 10, &[0], false) };
            let got = apply_with(&mut System, "test", &s, &mut |l| printed.push(l.to_string()));
            eprintln!("obtained: {got:?}");
            assert_eq!(printed, got.refused);
            assert!(
                got.policy == "fifo" && got.priority == 10
                    || got.refused.iter().any(|r| r.contains("SCHED_FIFO"))
            );
            assert!(got.cpus == [0] || got.refused.iter().any(|r| r.contains("pinning")));
            assert!(got.prefaulted_kib >= (STACK_PREFAULT / 1024) as u64);
            let back = apply_with(&mut System, "test", &rt(Policy::Other, 0, &[], false), &mut |_| {});
            assert_eq!(back.policy, "other");
        })
        .join()
        .expect("the test thread");
    }

    #[test]
    fn cpu_lists_read_like_taskset() {
        assert_eq!(cpu_list(&[0, 1, 2, 3, 6]), "0-3,6");
        assert_eq!(cpu_list(&[1]), "1");
        assert_eq!(cpu_list(&[]), "none");
    }
}
