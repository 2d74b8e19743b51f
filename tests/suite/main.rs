//! The integration tests, in one test binary: one link for the whole suite, and libtest runs
//! every test of every file side by side (each has an iceoryx2 domain and a folder of its own,
//! see `common`). A file holds the tests of one capability.

mod common;

mod analysis;
mod bridge;
mod crash;
mod devices;
mod durable;
mod experiment;
mod histograms;
mod joints;
mod keyboard;
mod live;
mod nao;
mod nodes;
mod pipeline;
mod reference;
mod ros2_devices;
mod status;
mod study;
mod watch;
