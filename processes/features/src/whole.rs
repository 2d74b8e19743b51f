//! The features of a state with several joints: one 2-D tile coding per joint
//! (`<theta_j, s_emg_j>`, [`StateLayout::PerJoint`]) or one tile coding of the whole arm's
//! state (every joint's angle and EMG signal, [`StateLayout::Whole`]).
//!
//! The whole state has `2 N` dimensions, so its tilings have `n^(2N)` tiles each: past
//! [`TileParams::max_features`] the tiles of each tiling are hashed into that tiling's equal
//! share of the bound, as tile coding software does for large spaces (Sutton and Barto, 9.5.4),
//! so that the weights' memory stays bounded whatever the number of joints. A tiling keeps its
//! own share, so the active indices stay distinct. For one joint the whole state is the paper's
//! `<theta, s_emg>` and its coding [`crate::TileCoder`]'s, to the index.

use crate::tiles::{ActiveFeatures, StateLayout, TileCoder, TileParams, TileParamsError};
use serde::{Deserialize, Serialize};

/// One tiling of the whole state: `n` tiles per dimension, its offset along each dimension (in
/// tile widths) and its first index.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Tiling {
    n: u32,
    offsets: Vec<f64>,
    base: u32,
}

/// The tile coding of the whole state over `dims` dimensions.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WholeTiles {
    dims: usize,
    tilings: Vec<Tiling>,
    /// Each tiling's share of the features when hashed, `None` when every tile has its own.
    hashed: Option<u32>,
    /// The baseline unit's index, if any.
    baseline: Option<u32>,
    num_features: usize,
}

impl WholeTiles {
    /// The coding of `dims` normalized state variables. Tiling `t` of `N_T` is shifted by
    /// `(2d + 1) t / N_T` (mod 1) of a tile along dimension `d`: for two dimensions the paper
    /// coder's `t / N_T` and `3t / N_T` (odd steps, so that the tilings do not line up).
    pub fn new(params: &TileParams, dims: usize) -> Result<Self, TileParamsError> {
        params.validate()?;
        let nt = params.tilings;
        let full: u128 = params.resolutions.iter().map(|&n| (n as u128).pow(dims as u32) * nt as u128).sum();
        let rows = params.tilings * params.resolutions.len();
        let baseline = usize::from(params.baseline);
        let hashed = (full + baseline as u128 > params.max_features as u128)
            .then(|| ((params.max_features - baseline) / rows) as u32);
        let mut tilings = Vec::with_capacity(rows);
        let mut base = 0u32;
        for &n in &params.resolutions {
            for t in 0..nt {
                let offsets = (0..dims).map(|d| (((2 * d + 1) * t) % nt) as f64 / nt as f64).collect();
                tilings.push(Tiling { n: n as u32, offsets, base });
                base += hashed.unwrap_or_else(|| (n as u32).pow(dims as u32));
            }
        }
        let baseline = params.baseline.then_some(base);
        Ok(Self {
            dims,
            tilings,
            hashed,
            baseline,
            num_features: base as usize + usize::from(params.baseline),
        })
    }

    /// The length of `x(s)`.
    pub fn num_features(&self) -> usize {
        self.num_features
    }

    /// The number of active features.
    pub fn num_active(&self) -> usize {
        self.tilings.len() + usize::from(self.baseline.is_some())
    }

    /// Whether the tiles are hashed into the bound.
    pub fn is_hashed(&self) -> bool {
        self.hashed.is_some()
    }

    /// The active features of the normalized state `u` (one value per dimension, each in
    /// [0, 1]; values outside are clamped, a NaN is 0).
    pub fn encode(&self, u: &[f64]) -> ActiveFeatures {
        assert_eq!(u.len(), self.dims, "a state of {} dimensions for a coding of {}", u.len(), self.dims);
        let mut x = ActiveFeatures::EMPTY;
        for tiling in &self.tilings {
            let n = f64::from(tiling.n);
            // The tile's cell along each dimension, as one number in base `n` (dimension 0 the
            // lowest digit), or hashed from the cells.
            let mut index: u64 = 0;
            let mut scale: u64 = 1;
            let mut hash: u64 = 0x243F_6A88_85A3_08D3;
            for (d, &v) in u.iter().enumerate() {
                let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
                let cell = (v * n + tiling.offsets[d]).min(n - 1.0) as u64;
                index += cell * scale;
                scale *= u64::from(tiling.n);
                hash = mix(hash ^ cell);
            }
            let local = match self.hashed {
                Some(share) => (hash % u64::from(share)) as u32,
                None => index as u32,
            };
            x.push(tiling.base + local);
        }
        if let Some(b) = self.baseline {
            x.push(b);
        }
        x
    }
}

/// The SplitMix64 finalizer: spreads the cells' bits over the whole hash.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The features of a state of `joints` joints, as `tiles.state` says: one block per joint, or
/// one block of the whole state.
#[derive(Debug, Clone)]
// One coder a process, built once: the paper's coder stays inline, out of a box the tick's
// coding would look through.
#[allow(clippy::large_enum_variant)]
pub enum StateCoder {
    /// Each joint's `<theta_j, s_emg_j>` by the paper's coder.
    PerJoint { coder: TileCoder, joints: usize },
    /// The whole state, `(theta_1, s_emg_1, theta_2, s_emg_2, ...)`.
    Whole { coder: WholeTiles },
}

impl StateCoder {
    /// The coder of `params` for `joints` joints (one joint: the paper's, whatever the layout).
    pub fn new(params: &TileParams, joints: usize) -> Result<Self, TileParamsError> {
        Ok(match params.state {
            StateLayout::Whole if joints > 1 => Self::Whole { coder: WholeTiles::new(params, 2 * joints)? },
            _ => Self::PerJoint { coder: TileCoder::new(params)?, joints: joints.max(1) },
        })
    }

    /// How many blocks a state's features have: one per joint, or one.
    pub fn blocks(&self) -> usize {
        match self {
            Self::PerJoint { joints, .. } => *joints,
            Self::Whole { .. } => 1,
        }
    }

    /// The length of each block's `x(s)`.
    pub fn num_features(&self) -> usize {
        match self {
            Self::PerJoint { coder, .. } => coder.num_features(),
            Self::Whole { coder } => coder.num_features(),
        }
    }

    /// Active features per block.
    pub fn num_active(&self) -> usize {
        match self {
            Self::PerJoint { coder, .. } => coder.num_active(),
            Self::Whole { coder } => coder.num_active(),
        }
    }

    /// Codes the normalized state (each joint's `u_theta` and `u_emg`) into `out`, one block
    /// per entry; returns the blocks written.
    pub fn encode(&self, u_theta: &[f64], u_emg: &[f64], out: &mut [ActiveFeatures]) -> usize {
        match self {
            Self::PerJoint { coder, joints } => {
                for j in 0..*joints {
                    out[j] = coder.encode(u_theta[j], u_emg[j]);
                }
                *joints
            }
            Self::Whole { coder } => {
                let mut u = [0.0; 2 * acrl_arm::MAX_JOINTS];
                let joints = coder.dims / 2;
                for j in 0..joints {
                    (u[2 * j], u[2 * j + 1]) = (u_theta[j], u_emg[j]);
                }
                out[0] = coder.encode(&u[..2 * joints]);
                1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn for_two_dimensions_it_is_the_paper_coder_to_the_index() {
        let p = TileParams::paper();
        let (whole, paper) = (WholeTiles::new(&p, 2).unwrap(), TileCoder::new(&p).unwrap());
        assert!(!whole.is_hashed());
        assert_eq!((whole.num_features(), whole.num_active()), (491, 16));
        let steps = 97;
        for a in 0..=steps {
            for b in 0..=steps {
                let (t, e) = (a as f64 / steps as f64, b as f64 / steps as f64);
                assert_eq!(whole.encode(&[t, e]), paper.encode(t, e), "({t}, {e})");
            }
        }
        assert_eq!(whole.encode(&[f64::NAN, 2.0]), paper.encode(f64::NAN, 2.0));
    }

    #[test]
    fn a_large_state_is_hashed_into_the_bound_with_distinct_indices() {
        let p = TileParams { state: StateLayout::Whole, max_features: 4096, ..TileParams::paper() };
        // Four joints: eight dimensions, 8^8 tiles a finest tiling.
        let coder = WholeTiles::new(&p, 8).unwrap();
        assert!(coder.is_hashed());
        assert!(coder.num_features() <= 4096, "{}", coder.num_features());
        assert_eq!(coder.num_active(), 16);
        let share = 4095 / 15;
        let mut finest: Vec<std::collections::HashSet<u32>> = vec![Default::default(); 5];
        for k in 0..2000 {
            let u: Vec<f64> = (0..8).map(|d| (mix(k * 8 + d) >> 11) as f64 / (1u64 << 53) as f64).collect();
            let x = coder.encode(&u);
            let idx = x.as_slice();
            assert_eq!(idx.len(), 16);
            assert!(idx.iter().all(|&i| (i as usize) < coder.num_features()));
            let distinct: std::collections::HashSet<_> = idx.iter().collect();
            assert_eq!(distinct.len(), 16, "{idx:?}");
            for (t, set) in finest.iter_mut().enumerate() {
                set.insert(idx[10 + t]);
            }
        }
        // 2000 states in distinct finest tiles fill nearly every slot of a tiling's share.
        for set in &finest {
            assert!(set.len() as f64 > 0.9 * share as f64, "{} of {share} slots", set.len());
        }
        // Nearby states share most tiles, as unhashed ones do.
        let a = coder.encode(&[0.5; 8]);
        let b = coder.encode(&[0.505; 8]);
        let shared = a.as_slice().iter().filter(|i| b.as_slice().contains(i)).count();
        assert!(shared >= 8, "{shared}");
    }

    #[test]
    fn per_joint_blocks_are_each_joints_paper_coding() {
        let p = TileParams::paper();
        let coder = StateCoder::new(&p, 3).unwrap();
        assert_eq!((coder.blocks(), coder.num_features(), coder.num_active()), (3, 491, 16));
        let paper = TileCoder::new(&p).unwrap();
        let mut out = [ActiveFeatures::EMPTY; 3];
        assert_eq!(coder.encode(&[0.1, 0.5, 0.9], &[0.2, 0.4, 0.6], &mut out), 3);
        assert_eq!(out[1], paper.encode(0.5, 0.4));
        let whole = StateCoder::new(&TileParams { state: StateLayout::Whole, ..p.clone() }, 1).unwrap();
        assert!(matches!(whole, StateCoder::PerJoint { .. }), "one joint is the paper's whatever the layout");
        let whole = StateCoder::new(&TileParams { state: StateLayout::Whole, ..p }, 2).unwrap();
        assert_eq!(whole.blocks(), 1);
        assert_eq!(whole.encode(&[0.1, 0.5], &[0.2, 0.4], &mut out), 1);
    }
}
