//! The live terminal dashboard: the person who rewards the arm from the keyboard sees the
//! target and actual angle, the policy, the reward and the loop's health while pressing keys,
//! and anyone can watch a run the same way from another terminal. Pure parts ([`keys`],
//! [`state`], [`render`]) are tested headless; [`terminal`] is the thin shell that takes over
//! and gives back the real terminal. What binds them to the pipeline is
//! `pipeline::roles::keyboard` (feedback) and `pipeline::watch` (read-only).

pub mod keys;
pub mod remote;
pub mod render;
pub mod state;
pub mod terminal;

pub use keys::{KeyAction, KeyBindings};
pub use render::{Chrome, render};
pub use state::DashboardState;
pub use terminal::{TerminalGuard, is_tty};
