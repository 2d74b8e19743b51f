//! The role runtime: everything a role process does around its own work, in one place.
//!
//! A role joins its run through a [`Session`] (the run folder, the configuration, its
//! generation, its status and results). A role that the loop's ticks drive declares a
//! [`TickRole`]: which topic wakes it, which it only reads, its state and its step; the
//! [`tick`] loop does the protocol: waiting, the warm-up round, end marks, ordering and
//! de-duplication by `seq`, the resend after a restart, saving and restoring the state after
//! every tick, hop latencies, progress and results. A role that runs on its own clock (the
//! EMG sampling free in realtime) declares a [`FreeRole`] for the [`free`] loop, the arm, the
//! loop's clock, a [`ClockRole`] for the [`clock`] loop, and the recorder, which reads every
//! topic at its own pace, a [`ReaderRole`] for the [`reader`] loop. The four share their
//! [`lifecycle`]. A node of the user's written in Rust runs its [`TickRole`] with [`serve`].

pub mod clock;
pub mod error;
pub mod free;
pub mod lifecycle;
pub mod node;
pub mod presses;
pub mod reader;
pub mod sequence;
pub mod session;
pub mod state;
pub mod tick;
pub mod wait;

pub use clock::{ClockRole, ClockRun};
pub use error::RoleError;
pub use free::FreeRole;
pub use node::serve;
pub use reader::ReaderRole;
pub use session::Session;
pub use tick::{Emit, Ready, Tick, TickRole, Wiring};
