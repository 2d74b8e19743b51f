//! The live view (`acrl run --live`): a Foxglove WebSocket server in the recorder's process
//! that offers every channel of the recording, with the same `ros2msg` schemas and the same
//! CDR bytes, while the run goes on. It is a [`Mirror`] of the recording, so it sees exactly
//! what the file gets, and it is off the tick's path twice over: the recorder is, and a
//! message for a slow viewer waits in the server's queue for that viewer (the oldest dropped
//! when it is full), never in the recorder.

use crate::pipeline::rt;
use crate::pipeline::runtime::RoleError;
use crate::record::{Mirror, MirrorError};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::net::SocketAddr;
use std::sync::Arc;

/// Messages queued per viewer before the oldest are dropped: about 10 s of every topic at 33 Hz.
const BACKLOG: usize = 4096;

/// Refuses an address the live view could not listen on (taken, or not this machine's), before
/// the run starts rather than in the recorder's log once it has.
pub fn check_free(addr: SocketAddr) -> Result<(), LiveError> {
    std::net::TcpListener::bind(addr).map(drop).map_err(|source| LiveError::Taken { addr, source })
}

/// A running live view.
pub struct Live {
    context: Arc<Context>,
    channels: Vec<Arc<RawChannel>>,
    server: Option<foxglove::WebSocketServerHandle>,
    /// The server's runtime: one worker thread, at the kernel's scheduling.
    runtime: Option<tokio::runtime::Runtime>,
    addr: SocketAddr,
}

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Its server's thread could not be started.
    #[error("live view: cannot start its thread: {0}")]
    Thread(std::io::Error),
    /// The address configured cannot be listened on (taken, or not this machine's).
    #[error("record.live: cannot listen on {addr}: {source}")]
    Taken { addr: SocketAddr, source: std::io::Error },
    /// Its server could not listen on the address.
    #[error("live view: cannot listen on {addr}: {source}")]
    Listen { addr: SocketAddr, source: Box<dyn std::error::Error + Send + Sync> },
}

/// The recorder stops with the live view's error as its own.
impl From<LiveError> for RoleError {
    fn from(e: LiveError) -> Self {
        RoleError::Recording(Box::new(e))
    }
}

impl Live {
    /// Starts serving on `addr` (port 0: any free port; [`Live::addr`] tells which).
    pub fn start(addr: SocketAddr, run_name: &str) -> Result<Self, LiveError> {
        // The recorder may be a SCHED_FIFO process; the server's thread must not be.
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("acrl-live")
            .on_thread_start(rt::leave)
            .enable_all()
            .build()
            .map_err(LiveError::Thread)?;
        let context = Context::new();
        let server = WebSocketServer::new()
            .name(format!("acrl {run_name}"))
            .bind(addr.ip().to_string(), addr.port())
            .context(&context)
            .message_backlog_size(BACKLOG)
            .tokio_runtime(runtime.handle())
            .start_blocking()
            .map_err(|e| LiveError::Listen { addr, source: Box::new(e) })?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(Self { context, channels: Vec::new(), server: Some(server), runtime: Some(runtime), addr })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The address to open in Foxglove ("Open connection").
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }
}

impl Mirror for Live {
    fn add_channel(&mut self, topic: &str, schema_name: &str, definition: &str) -> Result<(), MirrorError> {
        let schema = Schema::new(schema_name, "ros2msg", definition.as_bytes().to_vec());
        let channel = ChannelBuilder::new(topic)
            .message_encoding("cdr")
            .schema(schema)
            .context(&self.context)
            .build_raw()
            .map_err(|e| MirrorError::Channel {
                mirror: "live view",
                topic: topic.into(),
                source: Box::new(e),
            })?;
        self.channels.push(channel);
        Ok(())
    }

    fn log(&mut self, index: usize, cdr: &[u8], _log_time_ns: u64) {
        // The recording's log times are the monotonic clock's; a viewer's timeline is the
        // wall clock's, which the server stamps when it is not given a time.
        if let Some(channel) = self.channels.get(index) {
            channel.log_with_meta(cdr, PartialMetadata::default());
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        // Viewers are told the server is going; whatever is still queued for them is dropped.
        if let Some(server) = self.server.take() {
            server.stop().detach_all();
        }
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_timeout(std::time::Duration::from_millis(500));
        }
    }
}
