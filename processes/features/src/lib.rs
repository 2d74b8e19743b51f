//! Feature construction for the learner: the state `s = <theta, s_emg>` normalized to [0, 1]
//! (Section 4) and tile-coded into the sparse binary vector `x(s)`; with several joints, one
//! such coding per joint or one of the whole arm's state ([`StateCoder`]).
//!
//! Pure: no IPC, no clock, no I/O. The `features` process and the in-process experiment both
//! call [`TileCoder::encode`], so they produce the same indices for the same state.

mod normalize;
mod tiles;
mod whole;

pub use normalize::{Normalizer, RangeError};
pub use tiles::{
    ActiveFeatures, ActiveFeaturesError, DEFAULT_MAX_FEATURES, MAX_ACTIVE, StateLayout, TileCoder,
    TileParams, TileParamsError,
};
pub use whole::{StateCoder, WholeTiles};
