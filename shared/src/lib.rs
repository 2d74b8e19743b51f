//! What every `acrl` process links: the one typed [`config::Config`] (loaded from
//! `config/paper.toml` and overlays), the seeded random [`seeds`] of each component, the facts
//! of the world that more than one component needs ([`world`]), the pipeline's [`messages`]
//! and [`services`], the [`clock`] they are stamped with, and the [`storage`] that survives faults.

pub mod bridge;
pub mod clock;
pub mod config;
pub mod devices;
pub mod flags;
pub mod joints;
pub mod latency;
pub mod layout;
pub mod messages;
pub mod process;
pub mod realtime;
pub mod recording;
pub mod ros2;
pub mod seeds;
pub mod services;
pub mod state_file;
pub mod status_table;
pub mod storage;
pub mod world;

pub use config::{Config, ConfigError, HumanSource, Mode};
pub use joints::{JointSpec, MAX_JOINTS};
