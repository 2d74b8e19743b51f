//! The simulated devices' end of a serial line: a pseudo-terminal whose slave side, behind a
//! stable symlink, a backend opens as it would a USB serial adapter; the loop that serves a
//! simulated device on its master side; and the control by which a test (or `acrl sim-device`)
//! stops the device or pulls its plug.

use serial2::SerialPort;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};

/// What a simulated device was asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    /// End normally: the link goes away with the device.
    Stop,
    /// Disappear mid-run as an unplugged USB device does: the pty closes under the backend.
    Unplug,
}

/// How a simulated device's serving ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// It was stopped.
    Stopped,
    /// It was unplugged.
    Unplugged,
}

const RUNNING: u8 = 0;
const STOP: u8 = 1;
const UNPLUG: u8 = 2;

/// Stops or unplugs a simulated device from another thread; clones share the device.
#[derive(Debug, Clone, Default)]
pub struct SimControl(Arc<AtomicU8>);

impl SimControl {
    /// A control for a device that runs until told otherwise.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the device to end normally.
    pub fn stop(&self) {
        let _ = self.0.compare_exchange(RUNNING, STOP, Ordering::AcqRel, Ordering::Acquire);
    }

    /// Asks the device to vanish as if unplugged.
    pub fn unplug(&self) {
        let _ = self.0.compare_exchange(RUNNING, UNPLUG, Ordering::AcqRel, Ordering::Acquire);
    }

    /// What has been asked, if anything.
    pub fn request(&self) -> Option<Request> {
        match self.0.load(Ordering::Acquire) {
            STOP => Some(Request::Stop),
            UNPLUG => Some(Request::Unplug),
            _ => None,
        }
    }
}

/// How long the serving loop waits for input at most, so that it sees requests promptly.
const SLICE: Duration = Duration::from_millis(5);

/// Output the device holds for a reader that does not read, at most; streamed data beyond it
/// is dropped, as a USB device drops what its host does not fetch.
const OUTPUT_CAP: usize = 64 * 1024;

/// The master side of a pseudo-terminal, its slave reachable at a symlink.
#[derive(Debug)]
pub struct SimPty {
    master: SerialPort,
    /// Held open so the master never sees a hang-up while no backend has the slave open.
    _slave: OwnedFd,
    slave_path: PathBuf,
    link: PathBuf,
    out: Vec<u8>,
    dropped_bytes: u64,
}

/// A step of setting up or serving a simulated device's pty that failed: what, on which file,
/// and the system's reason.
#[derive(Debug, thiserror::Error)]
#[error("simulated device: {what} {}: {source}", path.display())]
pub struct PtyError {
    what: &'static str,
    path: PathBuf,
    source: std::io::Error,
}

fn os_err(what: &'static str, path: &Path, e: impl Into<std::io::Error>) -> PtyError {
    PtyError { what, path: path.to_path_buf(), source: e.into() }
}

impl SimPty {
    /// Opens a pseudo-terminal, puts its line discipline in raw mode and links its slave device
    /// at `link` (a stale symlink there is replaced; anything else is refused).
    pub fn create(link: &Path) -> Result<Self, PtyError> {
        use rustix::fs::OFlags;
        use rustix::pty::OpenptFlags;
        let ptmx = Path::new("/dev/ptmx");
        let flags = OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC;
        let master = rustix::pty::openpt(flags).map_err(|e| os_err("cannot open", ptmx, e))?;
        rustix::pty::grantpt(&master).map_err(|e| os_err("cannot grant", ptmx, e))?;
        rustix::pty::unlockpt(&master).map_err(|e| os_err("cannot unlock", ptmx, e))?;
        let name =
            rustix::pty::ptsname(&master, Vec::new()).map_err(|e| os_err("no slave name for", ptmx, e))?;
        let slave_path = PathBuf::from(name.to_string_lossy().into_owned());
        let slave = rustix::fs::open(
            &slave_path,
            OFlags::RDWR | OFlags::NOCTTY | OFlags::CLOEXEC,
            rustix::fs::Mode::empty(),
        )
        .map_err(|e| os_err("cannot open", &slave_path, e))?;
        let mut termios =
            rustix::termios::tcgetattr(&slave).map_err(|e| os_err("cannot configure", &slave_path, e))?;
        termios.make_raw();
        rustix::termios::tcsetattr(&slave, rustix::termios::OptionalActions::Now, &termios)
            .map_err(|e| os_err("cannot configure", &slave_path, e))?;
        // Non-blocking writes: a reader that stops reading must not stall the device.
        let fl = rustix::fs::fcntl_getfl(&master).map_err(|e| os_err("cannot configure", ptmx, e))?;
        rustix::fs::fcntl_setfl(&master, fl | OFlags::NONBLOCK)
            .map_err(|e| os_err("cannot configure", ptmx, e))?;

        match std::fs::symlink_metadata(link) {
            Ok(m) if m.file_type().is_symlink() => {
                std::fs::remove_file(link).map_err(|e| os_err("cannot replace the stale link", link, e))?;
            }
            Ok(_) => {
                let e =
                    std::io::Error::new(std::io::ErrorKind::AlreadyExists, "it exists and is not a symlink");
                return Err(os_err("will not replace", link, e));
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&slave_path, link)
            .map_err(|e| os_err("cannot create the link", link, e))?;
        let mut master = SerialPort::from(master);
        master.set_write_timeout(Duration::ZERO).map_err(|e| os_err("cannot configure", ptmx, e))?;
        Ok(Self {
            master,
            _slave: slave,
            slave_path,
            link: link.to_path_buf(),
            out: Vec::new(),
            dropped_bytes: 0,
        })
    }

    /// The symlink a backend opens.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// The slave device the link points to (`/dev/pts/N`).
    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// Reads what the backend sent, waiting at most `timeout`; 0 bytes if nothing came.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, PtyError> {
        self.master.set_read_timeout(timeout).map_err(|e| os_err("cannot configure", &self.slave_path, e))?;
        match self.master.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(os_err("cannot read from", &self.slave_path, e)),
        }
    }

    /// Queues `bytes` for the backend unless more than [`OUTPUT_CAP`] is already waiting and
    /// `droppable`; false if they were dropped.
    fn queue(&mut self, bytes: &[u8], droppable: bool) -> bool {
        if droppable && self.out.len() > OUTPUT_CAP {
            self.dropped_bytes += bytes.len() as u64;
            return false;
        }
        self.out.extend_from_slice(bytes);
        true
    }

    /// Writes as much of the queue as the pty takes now.
    fn flush(&mut self) -> Result<(), PtyError> {
        while !self.out.is_empty() {
            match self.master.write(&self.out) {
                Ok(0) => break,
                Ok(n) => {
                    self.out.drain(..n);
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(os_err("cannot write to", &self.slave_path, e)),
            }
        }
        Ok(())
    }
}

impl Drop for SimPty {
    fn drop(&mut self) {
        // Only our own link: a later device may have taken the name over.
        if std::fs::read_link(&self.link).is_ok_and(|target| target == self.slave_path) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}

/// Where a simulated device's output goes: bytes for the backend, in order.
#[derive(Debug, Default)]
pub struct Output {
    /// Replies, which are never dropped.
    pub(crate) replies: Vec<u8>,
    /// Streamed data, dropped when the backend does not keep up.
    pub(crate) stream: Vec<Vec<u8>>,
}

impl Output {
    /// Adds a reply.
    pub fn reply(&mut self, bytes: &[u8]) {
        self.replies.extend_from_slice(bytes);
    }

    /// Adds one streamed packet.
    pub fn stream(&mut self, bytes: Vec<u8>) {
        self.stream.push(bytes);
    }
}

/// A simulated device: what it answers to the bytes it receives, and what it sends by itself.
pub trait SimDevice {
    /// Takes bytes the backend wrote.
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Output);

    /// Sends what is due by `now`; returns when something is next due, if ever.
    fn poll(&mut self, now: Instant, out: &mut Output) -> Option<Instant>;

    /// Counts streamed packets the backend did not take in time.
    fn dropped(&mut self, _packets: u64) {}
}

/// Serves `device` on `pty` until `control` asks it to stop or unplug; dropping `pty`
/// afterwards removes the link and closes the line.
pub fn serve_device<D: SimDevice>(
    pty: &mut SimPty,
    device: &mut D,
    control: &SimControl,
) -> Result<Ending, PtyError> {
    let mut buf = [0u8; 4096];
    let mut out = Output::default();
    loop {
        match control.request() {
            Some(Request::Stop) => return Ok(Ending::Stopped),
            Some(Request::Unplug) => return Ok(Ending::Unplugged),
            None => {}
        }
        let now = Instant::now();
        let next = device.poll(now, &mut out);
        send(pty, device, &mut out)?;
        let wait = next.map_or(SLICE, |t| t.saturating_duration_since(Instant::now()).min(SLICE));
        let n = pty.read(&mut buf, wait)?;
        if n > 0 {
            device.receive(&buf[..n], Instant::now(), &mut out);
            send(pty, device, &mut out)?;
        }
    }
}

fn send<D: SimDevice>(pty: &mut SimPty, device: &mut D, out: &mut Output) -> Result<(), PtyError> {
    if !out.replies.is_empty() {
        pty.queue(&out.replies, false);
        out.replies.clear();
    }
    let mut dropped = 0;
    for packet in out.stream.drain(..) {
        if !pty.queue(&packet, true) {
            dropped += 1;
        }
    }
    if dropped > 0 {
        device.dropped(dropped);
    }
    pty.flush()
}

/// A simulated device served by a thread behind a fresh link, for the backends' tests: the
/// thread is stopped and joined when this is dropped.
#[cfg(test)]
pub(crate) struct SimThread<R: Send + 'static> {
    /// The link the backend under test opens.
    pub link: PathBuf,
    control: SimControl,
    thread: Option<std::thread::JoinHandle<Result<R, PtyError>>>,
}

#[cfg(test)]
impl<R: Send + 'static> SimThread<R> {
    /// Serves `serve` on a new pty behind the link `<tmp>/acrl-<kind>-<pid>-<name>`.
    pub fn start(
        kind: &str,
        name: &str,
        serve: impl FnOnce(SimPty, &SimControl) -> Result<R, PtyError> + Send + 'static,
    ) -> Self {
        let link = std::env::temp_dir().join(format!("acrl-{kind}-{}-{name}", std::process::id()));
        let pty = SimPty::create(&link).unwrap();
        let control = SimControl::new();
        let c = control.clone();
        let thread = Some(std::thread::spawn(move || serve(pty, &c)));
        Self { link, control, thread }
    }

    /// Stops the device and returns its report.
    pub fn stop(mut self) -> R {
        self.control.stop();
        self.join()
    }

    /// Unplugs the device (its link disappears) and returns its report.
    pub fn unplug(&mut self) -> R {
        self.control.unplug();
        self.join()
    }

    fn join(&mut self) -> R {
        self.thread.take().expect("the device is still served").join().unwrap().unwrap()
    }
}

#[cfg(test)]
impl<R: Send + 'static> Drop for SimThread<R> {
    fn drop(&mut self) {
        self.control.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Echoes every byte back, and streams one byte every millisecond once it got a `s`.
    #[derive(Default)]
    struct Echo {
        streaming: Option<Instant>,
    }

    impl SimDevice for Echo {
        fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Output) {
            out.reply(bytes);
            if bytes.contains(&b's') {
                self.streaming = Some(now);
            }
        }
        fn poll(&mut self, now: Instant, out: &mut Output) -> Option<Instant> {
            let next = self.streaming?;
            if now >= next {
                out.stream(vec![b'.']);
                self.streaming = Some(next + Duration::from_millis(1));
            }
            self.streaming
        }
    }

    pub(crate) fn temp_link(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("acrl-sim-{}-{name}", std::process::id()))
    }

    #[test]
    fn a_backend_talks_to_the_device_through_the_link_until_it_is_unplugged() {
        let link = temp_link("echo");
        let mut pty = SimPty::create(&link).unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), pty.slave_path());
        let control = SimControl::new();
        let c = control.clone();
        let device = std::thread::spawn(move || {
            let ending = serve_device(&mut pty, &mut Echo::default(), &c);
            drop(pty);
            ending
        });
        let mut port = SerialPort::open(&link, 115200).unwrap();
        port.set_read_timeout(Duration::from_millis(500)).unwrap();
        port.write_all(b"hello").unwrap();
        let mut got = [0u8; 5];
        port.read_exact(&mut got).unwrap();
        assert_eq!(&got, b"hello");
        port.write_all(b"s").unwrap();
        let mut stream = [0u8; 20];
        port.read_exact(&mut stream).unwrap();
        assert_eq!(stream[0], b's');
        assert!(stream[1..].iter().all(|&b| b == b'.'));

        control.unplug();
        assert_eq!(device.join().unwrap().unwrap(), Ending::Unplugged);
        assert!(std::fs::symlink_metadata(&link).is_err(), "the link goes with the device");
        // The line is dead: reads end (EOF or an error) instead of waiting, writes fail.
        let start = Instant::now();
        let mut rest = [0u8; 4096];
        let mut ended = false;
        while start.elapsed() < Duration::from_secs(1) {
            match port.read(&mut rest) {
                Ok(0) | Err(_) => {
                    ended = true;
                    break;
                }
                Ok(_) => continue,
            }
        }
        assert!(ended, "a read on an unplugged line must not block");
    }

    #[test]
    fn a_stale_link_is_replaced_and_a_file_is_not() {
        let link = temp_link("stale");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/nonexistent", &link).unwrap();
        let pty = SimPty::create(&link).unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), pty.slave_path());
        drop(pty);
        assert!(std::fs::symlink_metadata(&link).is_err());
        std::fs::write(&link, "x").unwrap();
        let e = SimPty::create(&link).unwrap_err().to_string();
        assert!(e.contains("not a symlink"), "{e}");
        std::fs::remove_file(&link).unwrap();
    }
}
