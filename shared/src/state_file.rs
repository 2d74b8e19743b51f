//! Crash-consistent state files: what a role needs to resume exactly where it stopped, kept
//! in the run folder and rewritten after every completed tick.
//!
//! The file is memory-mapped and holds a header and four slots. Each tick's write goes to the
//! older of slots 0 and 1: the payload first, then the slot's tick, length and checksum. A
//! `kill -9` loses nothing the page cache already holds; a process killed in the middle of a
//! write leaves that slot failing its checksum, and the other slot, one tick older, is used.
//!
//! A sync takes milliseconds (1.7 ms at the median on the development VM, 9 ms at p99), far
//! longer than a tick, so the ticks' slots are never synced. Instead the role takes a
//! checkpoint now and then ([`StateFile::checkpoint`], when it reports progress): the newest
//! slot is copied into the older of slots 2 and 3, which a thread of the file's own then syncs
//! while the role goes on; a checkpoint counts once it is synced, and its slot is not written
//! again before. After a power cut the newest whole slot of the four is restored: the last
//! synced checkpoint at worst. The file is allocated in full and synced when it is made, so
//! writing a slot can never fail for lack of space (a memory-mapped write would raise SIGBUS).
//! A file whose header is not this format, this version, this role or this configuration is
//! refused, never overwritten.

use crate::storage::{self, NoSpace};
use memmap2::MmapMut;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Identifies the format.
const MAGIC: [u8; 8] = *b"ACRLSTAT";
/// Bumped whenever the layout or a payload's encoding changes.
pub const STATE_VERSION: u32 = 15;
/// Slots 0 and 1 take the state after each tick, 2 and 3 the checkpoints.
const SLOTS: usize = 4;
/// Header: magic, version, role code, config hash, slot capacity.
const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 8;
/// Per slot: tick, payload length, checksum.
const SLOT_HEADER_LEN: usize = 8 + 8 + 8;

/// Why a state file cannot be used or written.
#[derive(Debug, thiserror::Error)]
pub enum StateFileError {
    /// The file could not be opened, sized or mapped.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The file exists but is not a usable state file of this run: it names what.
    #[error("{}: refused: {reason}; delete it, or run with --fresh, to start this role anew", path.display())]
    Refused {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file could not be allocated: its filesystem is full.
    #[error(transparent)]
    NoSpace(NoSpace),
    /// A state larger than the slots the file was made with.
    #[error("{}: a state of {len} bytes exceeds the slot size {capacity}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The state's length, bytes.
        len: usize,
        /// The slot's, bytes.
        capacity: usize,
    },
    /// The role's encoder could not write its state into the slot.
    #[error("{}: cannot encode the state: {source}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// An open state file.
pub struct StateFile {
    path: PathBuf,
    map: MmapMut,
    capacity: usize,
    /// The slot written last (0 or 1).
    newest: usize,
    /// Its tick.
    newest_tick: Option<u64>,
    /// The checkpoint slot written next (2 or 3), and the tick of the last one taken.
    next_checkpoint: usize,
    checkpointed: Option<u64>,
    syncer: Syncer,
}

/// The thread that syncs a state file's checkpoints while its role goes on.
struct Syncer {
    /// Hands it the tick of a checkpoint to sync.
    requests: Option<std::sync::mpsc::SyncSender<u64>>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// A checkpoint is being synced: its slot must not be written.
    busy: Arc<AtomicBool>,
    /// The tick of the newest checkpoint on the disk, plus one (0: none yet).
    synced: Arc<AtomicU64>,
}

impl Syncer {
    /// Starts the thread on `file` (a handle of its own on the state file), which first runs
    /// `on_start` (a role takes its scheduling back to the kernel's there: the thread only
    /// waits for the disk).
    fn start(file: File, on_start: fn()) -> std::io::Result<Self> {
        let (requests, received) = std::sync::mpsc::sync_channel::<u64>(1);
        let busy = Arc::new(AtomicBool::new(false));
        let synced = Arc::new(AtomicU64::new(0));
        let (b, s) = (busy.clone(), synced.clone());
        let thread = std::thread::Builder::new().name("state-sync".into()).spawn(move || {
            on_start();
            for tick in received {
                if file.sync_data().is_ok() {
                    s.store(tick + 1, Ordering::Release);
                }
                b.store(false, Ordering::Release);
            }
        })?;
        Ok(Self { requests: Some(requests), thread: Some(thread), busy, synced })
    }

    /// The tick of the newest checkpoint on the disk.
    fn synced(&self) -> Option<u64> {
        self.synced.load(Ordering::Acquire).checked_sub(1)
    }

    /// Waits until the checkpoint being synced, if any, is on the disk, and ends the thread.
    fn stop(&mut self) {
        self.requests = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Syncer {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The newest valid state in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Restored {
    /// The tick the state was written after.
    pub tick: u64,
    /// The payload.
    pub payload: Vec<u8>,
}

fn le_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("eight bytes"))
}

fn le_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes(b[..4].try_into().expect("four bytes"))
}

/// The checksum of a slot: CRC-32 over its tick, length and payload, widened to 64 bits with
/// the payload length so that an all-zero slot never checks out.
fn checksum(tick: u64, payload: &[u8]) -> u64 {
    let mut h = crc32fast::Hasher::new();
    h.update(&tick.to_le_bytes());
    h.update(&(payload.len() as u64).to_le_bytes());
    h.update(payload);
    (u64::from(h.finalize()) << 32) | (payload.len() as u64 ^ 0xA5A5_A5A5)
}

impl StateFile {
    /// Opens `path` for role `role` of a run whose configuration hashes to `config_hash`,
    /// creating it (with room for payloads of `capacity` bytes) if it does not exist, and
    /// starts the thread that syncs its checkpoints, which first runs `on_sync_start` (where a
    /// role gives that thread the kernel's scheduling: it only waits for the disk). Returns
    /// the file and the newest valid state in it, if any.
    pub fn open(
        path: &Path,
        role: u32,
        config_hash: u64,
        capacity: usize,
        on_sync_start: fn(),
    ) -> Result<(Self, Option<Restored>), StateFileError> {
        let io = |message: String| StateFileError::Io { path: path.to_path_buf(), message };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io(format!("cannot create the folder: {e}")))?;
        }
        let existed = path.exists();
        // A new file is made under another name and renamed into place once it has its
        // header, so a process killed while creating it leaves no half-made state file that a
        // later generation would have to refuse.
        let creating = path.with_extension("creating");
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(!existed)
            .open(if existed { path } else { &creating })
            .map_err(|e| io(format!("cannot open: {e}")))?;
        let len = file.metadata().map_err(|e| io(e.to_string()))?.len() as usize;
        // Every block the map will write is taken now (a file of an older build, or one being
        // created, may be sparse): on a full disk this fails here, naming the file.
        let allocate = |len: usize| {
            storage::allocate(&file, len as u64).map_err(|e| match storage::no_space(path, &e) {
                Some(full) => StateFileError::NoSpace(full),
                None => io(format!("cannot allocate {len} bytes: {e}")),
            })
        };
        if !existed || len == 0 {
            let total = slot_offset(capacity, SLOTS);
            allocate(total)?;
            // SAFETY: the file is this process's own, opened read-write and sized above; no
            // other process maps it while this role runs (one process per role).
            let mut map = unsafe { MmapMut::map_mut(&file) }.map_err(|e| io(format!("cannot map: {e}")))?;
            map[..8].copy_from_slice(&MAGIC);
            map[8..12].copy_from_slice(&STATE_VERSION.to_le_bytes());
            map[12..16].copy_from_slice(&role.to_le_bytes());
            map[16..24].copy_from_slice(&config_hash.to_le_bytes());
            map[24..32].copy_from_slice(&(capacity as u64).to_le_bytes());
            map.flush().map_err(|e| io(format!("cannot sync: {e}")))?;
            let syncer = syncer_of(path, &file, on_sync_start)?;
            if !existed {
                std::fs::rename(&creating, path).map_err(|e| io(format!("cannot create: {e}")))?;
                if let Some(dir) = path.parent() {
                    storage::sync_dir(dir).map_err(|e| io(format!("cannot sync its folder: {e}")))?;
                }
            }
            let file = Self {
                path: path.to_path_buf(),
                map,
                capacity,
                newest: 1,
                newest_tick: None,
                next_checkpoint: 2,
                checkpointed: None,
                syncer,
            };
            return Ok((file, None));
        }
        allocate(len)?;
        // SAFETY: as above; `parse` checks the length against the header before any access.
        let map = unsafe { MmapMut::map_mut(&file) }.map_err(|e| io(format!("cannot map: {e}")))?;
        let parsed = parse(&map, path, role, config_hash)?;
        let syncer = syncer_of(path, &file, on_sync_start)?;
        let newest_tick = parsed.restored.as_ref().map(|r| r.tick);
        let file = Self {
            path: path.to_path_buf(),
            map,
            capacity: parsed.capacity,
            newest: parsed.newest,
            newest_tick,
            next_checkpoint: parsed.next_checkpoint,
            checkpointed: None,
            syncer,
        };
        Ok((file, parsed.restored))
    }

    /// Reads the newest valid state of someone else's file (an earlier generation of the
    /// role) without changing it; `None` if the file does not exist or holds no state yet.
    pub fn read(path: &Path, role: u32, config_hash: u64) -> Result<Option<Restored>, StateFileError> {
        match std::fs::read(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => {
                Err(StateFileError::Io { path: path.to_path_buf(), message: format!("cannot read: {e}") })
            }
            Ok(bytes) => parse(&bytes, path, role, config_hash).map(|p| p.restored),
        }
    }

    fn slot_offset(&self, slot: usize) -> usize {
        slot_offset(self.capacity, slot)
    }

    /// Writes `payload` as the state after tick `tick` into the older slot. Fails only if it
    /// does not fit the capacity the file was created with, and then writes nothing.
    pub fn write(&mut self, tick: u64, payload: &[u8]) -> Result<(), StateFileError> {
        if payload.len() > self.capacity {
            let (path, len, capacity) = (self.path.clone(), payload.len(), self.capacity);
            return Err(StateFileError::TooLarge { path, len, capacity });
        }
        self.write_with(tick, |slot| {
            slot[..payload.len()].copy_from_slice(payload);
            Ok::<_, std::convert::Infallible>(payload.len())
        })
    }

    /// Writes the state after tick `tick` into the older slot, letting `encode` write the
    /// payload straight into it (no copy through a buffer) and return its length. An error of
    /// `encode` (the payload does not fit, say) leaves that slot invalid and the newest one
    /// as it was.
    pub fn write_with<E>(
        &mut self,
        tick: u64,
        encode: impl FnOnce(&mut [u8]) -> Result<usize, E>,
    ) -> Result<(), StateFileError>
    where
        E: std::error::Error + Send + Sync + 'static,
    {
        let slot = 1 - self.newest;
        let o = self.slot_offset(slot);
        // Invalidate the slot first, so a half-written payload is never taken for a whole one.
        self.map[o + 16..o + 24].copy_from_slice(&0u64.to_le_bytes());
        std::sync::atomic::fence(std::sync::atomic::Ordering::Release);
        let area = o + SLOT_HEADER_LEN..o + SLOT_HEADER_LEN + self.capacity;
        let len = encode(&mut self.map[area.clone()])
            .map_err(|e| StateFileError::Encode { path: self.path.clone(), source: Box::new(e) })?
            .min(self.capacity);
        self.map[o..o + 8].copy_from_slice(&tick.to_le_bytes());
        self.map[o + 8..o + 16].copy_from_slice(&(len as u64).to_le_bytes());
        std::sync::atomic::fence(std::sync::atomic::Ordering::Release);
        let sum = checksum(tick, &self.map[area.start..area.start + len]);
        self.map[o + 16..o + 24].copy_from_slice(&sum.to_le_bytes());
        self.newest = slot;
        self.newest_tick = Some(tick);
        Ok(())
    }

    /// Takes a checkpoint of the newest state, unless one is still being synced: copies it into
    /// a checkpoint slot, which the file's thread syncs meanwhile. Returns the tick of the
    /// newest checkpoint on the disk: what may count as written. Takes no time on the caller's
    /// thread beyond the copy.
    pub fn checkpoint(&mut self) -> Option<u64> {
        let tick = self.newest_tick?;
        if self.checkpointed != Some(tick) && !self.syncer.busy.load(Ordering::Acquire) {
            let (from, to) = (self.slot_offset(self.newest), self.slot_offset(self.next_checkpoint));
            let len = SLOT_HEADER_LEN + self.capacity;
            // Invalidated first: a copy cut short by a kill never checks out.
            self.map[to + 16..to + 24].copy_from_slice(&0u64.to_le_bytes());
            self.map.copy_within(from + 16..from + len, to + 16);
            self.map.copy_within(from..from + 16, to);
            self.next_checkpoint = 5 - self.next_checkpoint;
            self.checkpointed = Some(tick);
            // Busy before the request goes: the thread may sync it and clear the flag before
            // this thread runs again (a SCHED_FIFO role held off by the kernel's throttling),
            // and a flag set after that would stay set, with no sync ever asked for again.
            self.syncer.busy.store(true, Ordering::Release);
            if self.syncer.requests.as_ref().is_none_or(|r| r.try_send(tick).is_err()) {
                self.syncer.busy.store(false, Ordering::Release);
            }
        }
        self.syncer.synced()
    }

    /// Waits until every slot is on the disk: at a role's end.
    pub fn sync(&mut self) -> Result<(), StateFileError> {
        self.syncer.stop();
        self.map.flush().map_err(|e| StateFileError::Io {
            path: self.path.clone(),
            message: format!("cannot sync: {e}"),
        })?;
        if let Some(tick) = self.newest_tick {
            self.syncer.synced.store(tick + 1, Ordering::Release);
        }
        Ok(())
    }

    /// The largest payload the file holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The tick of the newest state written or restored.
    pub fn newest_tick(&self) -> Option<u64> {
        self.newest_tick
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The syncer of a state file opened as `file`: a thread with a handle of its own.
fn syncer_of(path: &Path, file: &File, on_start: fn()) -> Result<Syncer, StateFileError> {
    let io = |e: std::io::Error| StateFileError::Io {
        path: path.to_path_buf(),
        message: format!("cannot start the thread that syncs it: {e}"),
    };
    Syncer::start(file.try_clone().map_err(io)?, on_start).map_err(io)
}

enum SlotState {
    Empty,
    Corrupt,
    Valid(Restored),
}

fn slot_offset(capacity: usize, slot: usize) -> usize {
    HEADER_LEN + slot * (SLOT_HEADER_LEN + capacity)
}

fn read_slot(bytes: &[u8], capacity: usize, slot: usize) -> SlotState {
    let o = slot_offset(capacity, slot);
    let tick = le_u64(&bytes[o..]);
    let len = le_u64(&bytes[o + 8..]) as usize;
    let sum = le_u64(&bytes[o + 16..]);
    if len == 0 && sum == 0 && tick == 0 {
        return SlotState::Empty;
    }
    if len > capacity {
        return SlotState::Corrupt;
    }
    let payload = &bytes[o + SLOT_HEADER_LEN..o + SLOT_HEADER_LEN + len];
    if checksum(tick, payload) != sum {
        return SlotState::Corrupt;
    }
    SlotState::Valid(Restored { tick, payload: payload.to_vec() })
}

/// What [`parse`] finds in a state file.
struct Parsed {
    capacity: usize,
    /// The tick slot (0 or 1) written last, and the checkpoint slot (2 or 3) to write next.
    newest: usize,
    next_checkpoint: usize,
    /// The newest whole state of the four slots.
    restored: Option<Restored>,
}

/// Checks a state file's header and slots: its capacity, the newest valid slots and the state.
fn parse(bytes: &[u8], path: &Path, role: u32, config_hash: u64) -> Result<Parsed, StateFileError> {
    let refuse = |reason: String| StateFileError::Refused { path: path.to_path_buf(), reason };
    let len = bytes.len();
    if len < HEADER_LEN {
        return Err(refuse(format!("{len} bytes is too short for a state file")));
    }
    if bytes[..8] != MAGIC {
        return Err(refuse("not an acrl state file".into()));
    }
    let version = le_u32(&bytes[8..12]);
    if version != STATE_VERSION {
        return Err(refuse(format!("state format version {version}, this build reads {STATE_VERSION}")));
    }
    let file_role = le_u32(&bytes[12..16]);
    if file_role != role {
        return Err(refuse(format!("it belongs to role {file_role}, not role {role}")));
    }
    let file_hash = le_u64(&bytes[16..24]);
    if file_hash != config_hash {
        return Err(refuse(format!(
            "it was written under another configuration (hash {file_hash:016x}, this run {config_hash:016x})"
        )));
    }
    let cap = le_u64(&bytes[24..32]) as usize;
    if len != slot_offset(cap, SLOTS) {
        return Err(refuse(format!("its length {len} does not match its slot size {cap}")));
    }
    let slots: Vec<SlotState> = (0..SLOTS).map(|i| read_slot(bytes, cap, i)).collect();
    let valid = |i: usize| match &slots[i] {
        SlotState::Valid(r) => Some(r.tick),
        _ => None,
    };
    let newer = |a: usize, b: usize| if valid(b) > valid(a) { b } else { a };
    let best = (0..SLOTS)
        .filter(|i| valid(*i).is_some())
        .fold(None, |best: Option<usize>, i| Some(best.map_or(i, |b| newer(b, i))));
    if best.is_none() && slots.iter().any(|s| matches!(s, SlotState::Corrupt)) {
        return Err(refuse("every slot fails its checksum".into()));
    }
    let restored = best.map(|i| match &slots[i] {
        SlotState::Valid(r) => r.clone(),
        _ => unreachable!("the best slot is valid"),
    });
    // The next tick goes to the other of slots 0 and 1 than the newer; a file with neither
    // writes slot 0 first. The next checkpoint goes over the older of 2 and 3.
    let newest = if valid(0).is_none() && valid(1).is_none() { 1 } else { newer(0, 1) };
    let next_checkpoint = if newer(2, 3) == 2 && valid(2).is_some() { 3 } else { 2 };
    Ok(Parsed { capacity: cap, newest, next_checkpoint, restored })
}

/// The hash by which a state file is tied to one configuration: the first 8 bytes of the
/// SHA-256 of the resolved configuration's TOML.
pub fn config_hash(config_toml: &str) -> u64 {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(config_toml.as_bytes());
    u64::from_le_bytes(d[..8].try_into().expect("eight bytes"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("acrl-state-{}-{name}", std::process::id()));
        let _ = std::fs::remove_file(&p);
        p
    }

    #[test]
    fn writes_alternate_and_the_newest_is_restored() {
        let p = tmp("alternate");
        let (mut f, r) = StateFile::open(&p, 3, 42, 64, || {}).unwrap();
        assert_eq!(r, None);
        for tick in 0..5u64 {
            f.write(tick, format!("state {tick}").as_bytes()).unwrap();
        }
        drop(f);
        let (f, r) = StateFile::open(&p, 3, 42, 64, || {}).unwrap();
        assert_eq!(r, Some(Restored { tick: 4, payload: b"state 4".to_vec() }));
        assert_eq!(f.newest_tick(), Some(4));
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn a_torn_slot_falls_back_to_the_other_one() {
        let p = tmp("torn");
        let (mut f, _) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        f.write(10, b"ten").unwrap();
        f.write(11, b"eleven").unwrap();
        drop(f);
        // Corrupt the newest slot's payload (slot 1: the first write went to slot 0).
        let mut bytes = std::fs::read(&p).unwrap();
        let o = HEADER_LEN + (SLOT_HEADER_LEN + 32) + SLOT_HEADER_LEN;
        bytes[o] ^= 0xFF;
        std::fs::write(&p, &bytes).unwrap();
        let (_, r) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        assert_eq!(r.unwrap().tick, 10);
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn a_file_of_another_kind_is_refused_naming_it() {
        let p = tmp("refused");
        let (mut f, _) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        f.write(1, b"x").unwrap();
        drop(f);
        let err = |r: Result<(StateFile, Option<Restored>), StateFileError>| match r {
            Err(e @ StateFileError::Refused { .. }) => e.to_string(),
            Err(e) => panic!("not refused: {e}"),
            Ok(_) => panic!("accepted"),
        };
        let e = err(StateFile::open(&p, 1, 8, 32, || {}));
        assert!(e.contains("another configuration") && e.contains(&p.display().to_string()), "{e}");
        assert!(e.contains("--fresh"), "{e}");
        assert!(err(StateFile::open(&p, 2, 7, 32, || {})).contains("role 1"));
        // Both slots corrupt: refused, and the file is left as it was.
        let mut bytes = std::fs::read(&p).unwrap();
        for slot in 0..2 {
            let o = HEADER_LEN + slot * (SLOT_HEADER_LEN + 32);
            bytes[o + 16] ^= 1;
            bytes[o] = 9;
        }
        std::fs::write(&p, &bytes).unwrap();
        assert!(err(StateFile::open(&p, 1, 7, 32, || {})).contains("checksum"));
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "never overwritten");
        std::fs::write(&p, b"garbage that is long enough to have a header").unwrap();
        assert!(err(StateFile::open(&p, 1, 7, 32, || {})).contains("not an acrl state file"));
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn a_checkpoint_outlives_both_tick_slots() {
        let p = tmp("checkpoint");
        let (mut f, _) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        assert_eq!(f.checkpoint(), None, "nothing to take yet");
        f.write(1, b"one").unwrap();
        f.checkpoint();
        f.write(2, b"two").unwrap();
        f.write(3, b"three").unwrap();
        // Dropping the file waits for its thread: the checkpoint of tick 1 is on the disk.
        drop(f);
        // A power cut tore both tick slots (the page cache held them, not the disk).
        let mut bytes = std::fs::read(&p).unwrap();
        for slot in 0..2 {
            bytes[HEADER_LEN + slot * (SLOT_HEADER_LEN + 32) + SLOT_HEADER_LEN] ^= 0xFF;
        }
        std::fs::write(&p, &bytes).unwrap();
        let (mut f, r) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        assert_eq!(r, Some(Restored { tick: 1, payload: b"one".to_vec() }));
        // Written on from there, the next tick goes to a tick slot and counts once synced.
        f.write(2, b"two").unwrap();
        f.sync().unwrap();
        assert_eq!(f.checkpoint(), Some(2));
        drop(f);
        let (_, r) = StateFile::open(&p, 1, 7, 32, || {}).unwrap();
        assert_eq!(r.unwrap().tick, 2);
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn oversized_state_is_an_error_not_a_panic() {
        let p = tmp("oversized");
        let (mut f, _) = StateFile::open(&p, 1, 7, 4, || {}).unwrap();
        f.write(1, b"one").unwrap();
        let e = f.write(2, b"too long").unwrap_err().to_string();
        assert_eq!(e, format!("{}: a state of 8 bytes exceeds the slot size 4", p.display()));
        drop(f);
        // The failed write left the slots alone: the state of tick 1 is still there.
        let (_, r) = StateFile::open(&p, 1, 7, 4, || {}).unwrap();
        assert_eq!(r, Some(Restored { tick: 1, payload: b"one".to_vec() }));
        let _ = std::fs::remove_file(&p);
    }
}
