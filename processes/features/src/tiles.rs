//! Multi-resolution tile coding of the 2-D normalized state (Section 4): `N_T` offset tilings at
//! each resolution of `N_R`, plus one always-active baseline unit. With the paper's `N_T = 5`,
//! `N_R = [3, 5, 8]` that is `5*3^2 + 5*5^2 + 5*8^2 + 1 = 491` features, of which exactly
//! `m = 16` are active.

use serde::{Deserialize, Serialize};

/// Room for the active indices of any configuration the config accepts.
pub const MAX_ACTIVE: usize = 32;

/// The tile-coding parameters of Section 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TileParams {
    /// `N_T`: offset tilings per resolution.
    pub tilings: usize,
    /// `N_R`: tiles per dimension, one entry per resolution level.
    pub resolutions: Vec<usize>,
    /// Whether the single always-active baseline unit is appended.
    pub baseline: bool,
}

/// Why a set of tile parameters is unusable.
#[derive(Debug, Clone, PartialEq)]
pub enum TileParamsError {
    /// `tilings` is 0.
    NoTilings,
    /// No resolution level is given.
    NoResolutions,
    /// A resolution level is 0.
    ZeroResolution { level: usize },
    /// More active features than [`MAX_ACTIVE`].
    TooManyActive { active: usize },
    /// More features than a `u32` index can name.
    TooManyFeatures { features: u128 },
}

impl std::fmt::Display for TileParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoTilings => write!(f, "at least one tiling is needed"),
            Self::NoResolutions => write!(f, "at least one resolution level is needed"),
            Self::ZeroResolution { level } => write!(f, "resolution level {level} is 0"),
            Self::TooManyActive { active } => {
                write!(f, "{active} active features exceed the limit of {MAX_ACTIVE}")
            }
            Self::TooManyFeatures { features } => {
                write!(f, "{features} features exceed the limit of {} (32-bit indices)", u32::MAX)
            }
        }
    }
}

impl std::error::Error for TileParamsError {}

impl TileParams {
    /// The paper's tiling: 5 offset tilings at resolutions 3, 5 and 8, plus the baseline unit.
    pub fn paper() -> Self {
        Self { tilings: 5, resolutions: vec![3, 5, 8], baseline: true }
    }

    /// Checks the parameters; [`TileCoder::new`] calls it.
    pub fn validate(&self) -> Result<(), TileParamsError> {
        if self.tilings == 0 {
            return Err(TileParamsError::NoTilings);
        }
        if self.resolutions.is_empty() {
            return Err(TileParamsError::NoResolutions);
        }
        if let Some(level) = self.resolutions.iter().position(|&n| n == 0) {
            return Err(TileParamsError::ZeroResolution { level });
        }
        let active = self.tilings * self.resolutions.len() + usize::from(self.baseline);
        if active > MAX_ACTIVE {
            return Err(TileParamsError::TooManyActive { active });
        }
        let per_tiling: u128 = self.resolutions.iter().map(|&n| (n as u128) * (n as u128)).sum();
        let features = per_tiling * self.tilings as u128 + u128::from(self.baseline);
        if features > u128::from(u32::MAX) {
            return Err(TileParamsError::TooManyFeatures { features });
        }
        Ok(())
    }
}

/// The indices of the active (value 1) features of `x(s)`, in a fixed-size array.
///
/// Every index is distinct and below [`TileCoder::num_features`]; the order is fixed (resolution
/// level, then tiling, then the baseline), so sums over them are reproducible to the bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActiveFeatures {
    len: u8,
    indices: [u32; MAX_ACTIVE],
}

impl ActiveFeatures {
    /// An empty set, to be filled with [`ActiveFeatures::push`].
    pub const EMPTY: Self = Self { len: 0, indices: [0; MAX_ACTIVE] };

    /// The active indices.
    #[inline]
    pub fn as_slice(&self) -> &[u32] {
        &self.indices[..usize::from(self.len)]
    }

    /// How many features are active (`m`).
    #[inline]
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True if no feature is active.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends an index; panics only past [`MAX_ACTIVE`], which validated parameters rule out.
    pub fn push(&mut self, index: u32) {
        self.indices[usize::from(self.len)] = index;
        self.len += 1;
    }

    /// Rebuilds a set from indices carried in a message; `None` if there are too many.
    pub fn from_slice(indices: &[u32]) -> Option<Self> {
        if indices.len() > MAX_ACTIVE {
            return None;
        }
        let mut set = Self::EMPTY;
        for &i in indices {
            set.push(i);
        }
        Some(set)
    }
}

/// The tilings of one resolution: `n` tiles per dimension in each.
#[derive(Debug, Clone)]
struct Level {
    /// `n` and `n - 1` as floats, kept to spare the conversions per state.
    n: f64,
    last: f64,
    resolution: u32,
    tilings: Vec<Tiling>,
}

/// One tiling: its offset (in tile widths, per dimension) and its first index.
#[derive(Debug, Clone, Copy)]
struct Tiling {
    offset: [f64; 2],
    base: u32,
}

/// The tile coder `x(s)` of Section 4.
#[derive(Debug, Clone)]
pub struct TileCoder {
    levels: Vec<Level>,
    num_features: usize,
    num_tilings: usize,
    baseline: Option<u32>,
}

impl TileCoder {
    /// Builds the tilings. Each tiling has exactly `n^2` tiles, as the paper's feature count
    /// requires; our choice where the paper is silent: tiling `t` of `N_T` is shifted by
    /// `t/N_T` of a tile width along `theta` and `3t/N_T` (mod 1) along `s_emg` (asymmetric
    /// offsets, so that tilings do not all line up on the diagonal), and a shifted tiling's
    /// edge tiles absorb the overhang, so 0 and 1 fall inside the first and last tile.
    pub fn new(params: &TileParams) -> Result<Self, TileParamsError> {
        params.validate()?;
        let nt = params.tilings;
        let mut base = 0usize;
        let mut levels = Vec::with_capacity(params.resolutions.len());
        for &n in &params.resolutions {
            let tilings = (0..nt)
                .map(|t| {
                    let offset = [(t % nt) as f64 / nt as f64, ((3 * t) % nt) as f64 / nt as f64];
                    let tiling = Tiling { offset, base: base as u32 };
                    base += n * n;
                    tiling
                })
                .collect();
            levels.push(Level { n: n as f64, last: (n - 1) as f64, resolution: n as u32, tilings });
        }
        let baseline = params.baseline.then_some(base as u32);
        let num_features = base + usize::from(params.baseline);
        Ok(Self { levels, num_features, num_tilings: nt * params.resolutions.len(), baseline })
    }

    /// The length of `x(s)` (491 for the paper's parameters).
    pub fn num_features(&self) -> usize {
        self.num_features
    }

    /// The number of active features `m` (16 for the paper's parameters).
    pub fn num_active(&self) -> usize {
        self.num_tilings + usize::from(self.baseline.is_some())
    }

    /// The active features of the normalized state `(theta, s_emg)`, each in [0, 1]
    /// (values outside are clamped).
    pub fn encode(&self, theta: f64, s_emg: f64) -> ActiveFeatures {
        let u = [clamp01(theta), clamp01(s_emg)];
        let mut indices = [0; MAX_ACTIVE];
        // Filled in place, with no length update per tiling. Validated parameters have at most
        // `MAX_ACTIVE` indices, a power of two, so `k % MAX_ACTIVE` is `k`, and spares the check.
        let mut k = 0;
        for level in &self.levels {
            // `u n` is the same in every tiling of a level.
            let scaled = [u[0] * level.n, u[1] * level.n];
            for tiling in &level.tilings {
                // floor(u n + offset) lies in [0, n]; the last tile also takes what is past it.
                // With u clamped the sum is never NaN, so a comparison does for `f64::min`.
                let cell = |d: usize| {
                    let v = scaled[d] + tiling.offset[d];
                    let v = if v < level.last { v } else { level.last };
                    // SAFETY: `u` is in [0, 1] and the offset in [0, 1), so `v` is finite and in
                    // [0, n - 1] after the comparison, below 2^32 as validated parameters have
                    // fewer features than that; the conversion truncates it exactly, where the
                    // checked cast would clamp it to [0, 2^32) again, twice per tiling.
                    unsafe { v.to_int_unchecked::<u32>() }
                };
                indices[k % MAX_ACTIVE] = tiling.base + cell(1) * level.resolution + cell(0);
                k += 1;
            }
        }
        if let Some(b) = self.baseline {
            indices[k % MAX_ACTIVE] = b;
        }
        ActiveFeatures { len: self.num_active() as u8, indices }
    }
}

fn clamp01(v: f64) -> f64 {
    if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> TileCoder {
        TileCoder::new(&TileParams::paper()).unwrap()
    }

    fn shared(a: &ActiveFeatures, b: &ActiveFeatures) -> usize {
        a.as_slice().iter().filter(|i| b.as_slice().contains(i)).count()
    }

    #[test]
    fn paper_counts_491_features_16_active() {
        let tc = paper();
        assert_eq!(tc.num_features(), 491);
        assert_eq!(tc.num_active(), 16);
        assert_eq!(tc.encode(0.3, 0.7).len(), 16);
    }

    #[test]
    fn indices_distinct_in_range_and_one_per_tiling() {
        let tc = paper();
        let steps = 41;
        for a in 0..=steps {
            for b in 0..=steps {
                let x = tc.encode(a as f64 / steps as f64, b as f64 / steps as f64);
                let idx = x.as_slice();
                assert_eq!(idx.len(), 16);
                // Tiling k owns the index block [base_k, base_k + n_k^2).
                let tilings = tc.levels.iter().flat_map(|l| l.tilings.iter().map(move |t| (l, t)));
                for (k, (level, tiling)) in tilings.enumerate() {
                    let lo = tiling.base;
                    let hi = lo + level.resolution * level.resolution;
                    assert!((lo..hi).contains(&idx[k]), "tiling {k} gave {}", idx[k]);
                }
                assert_eq!(idx[15], 490, "the baseline unit is always active");
                assert!(idx.iter().all(|&i| (i as usize) < tc.num_features()));
            }
        }
    }

    #[test]
    fn edges_zero_and_one_are_valid_and_distinct() {
        let tc = paper();
        for (t, s) in [(0.0, 0.0), (1.0, 1.0), (0.0, 1.0), (1.0, 0.0)] {
            assert_eq!(tc.encode(t, s).len(), 16);
        }
        // Out-of-range and NaN inputs clamp instead of indexing out of bounds.
        assert_eq!(tc.encode(-1.0, 2.0), tc.encode(0.0, 1.0));
        assert_eq!(tc.encode(f64::NAN, 0.5), tc.encode(0.0, 0.5));
    }

    #[test]
    fn nearby_states_share_tiles_distant_ones_do_not() {
        let tc = paper();
        let a = tc.encode(0.50, 0.50);
        let near = tc.encode(0.51, 0.505);
        assert!(shared(&a, &near) >= 12, "shared {}", shared(&a, &near));
        let far = tc.encode(1.0, 1.0);
        assert_eq!(shared(&tc.encode(0.0, 0.0), &far), 1, "only the baseline");
        let mid_far = tc.encode(0.95, 0.05);
        assert!(shared(&tc.encode(0.05, 0.95), &mid_far) == 1);
    }

    #[test]
    fn resolution_differences_change_generalization() {
        // Moving one finest tile width changes some fine tilings but no coarse one more often.
        let tc = paper();
        let a = tc.encode(0.40, 0.40);
        let b = tc.encode(0.40 + 1.0 / 8.0, 0.40);
        let coarse_changed = (0..5).filter(|&k| a.as_slice()[k] != b.as_slice()[k]).count();
        let fine_changed = (10..15).filter(|&k| a.as_slice()[k] != b.as_slice()[k]).count();
        assert_eq!(fine_changed, 5);
        assert!(coarse_changed < 5);
    }

    #[test]
    fn invalid_parameters_are_refused() {
        let mut p = TileParams::paper();
        p.resolutions = vec![3, 0, 8];
        assert_eq!(TileCoder::new(&p).unwrap_err(), TileParamsError::ZeroResolution { level: 1 });
        p.resolutions.clear();
        assert_eq!(TileCoder::new(&p).unwrap_err(), TileParamsError::NoResolutions);
        let p = TileParams { tilings: 0, ..TileParams::paper() };
        assert_eq!(TileCoder::new(&p).unwrap_err(), TileParamsError::NoTilings);
        let p = TileParams { tilings: 20, ..TileParams::paper() };
        assert!(matches!(TileCoder::new(&p), Err(TileParamsError::TooManyActive { .. })));
        // Indices are 32-bit (and the cell conversion relies on it): 65,536^2 tiles do not fit.
        let p = TileParams { tilings: 1, resolutions: vec![65_536], baseline: false };
        assert_eq!(TileCoder::new(&p).unwrap_err(), TileParamsError::TooManyFeatures { features: 1 << 32 });
    }

    #[test]
    fn encode_gives_the_indices_of_the_direct_formula() {
        // The formula as written in the paper's terms, with `f64::min` and one push per tiling.
        let direct = |tc: &TileCoder, theta: f64, s_emg: f64| {
            let u = [clamp01(theta), clamp01(s_emg)];
            let mut active = ActiveFeatures::EMPTY;
            for level in &tc.levels {
                for t in &level.tilings {
                    let cell = |d: usize| (u[d] * level.n + t.offset[d]).min(level.last) as u32;
                    active.push(t.base + cell(1) * level.resolution + cell(0));
                }
            }
            if let Some(b) = tc.baseline {
                active.push(b);
            }
            active
        };
        let other = TileParams { tilings: 3, resolutions: vec![1, 4, 7], baseline: false };
        // Every tile edge of every tiling of both (multiples of 1/120 and of 1/84) and between.
        let steps = 120 * 7 * 2;
        let edges = [-0.5, -0.0, f64::NAN, f64::INFINITY, 1.0 + f64::EPSILON, 1.0 - f64::EPSILON / 2.0];
        let grid = (0..=steps).map(|a| a as f64 / steps as f64).chain(edges);
        let values: Vec<f64> = grid.collect();
        for tc in [paper(), TileCoder::new(&other).unwrap()] {
            for &a in &values {
                for &b in &values {
                    assert_eq!(tc.encode(a, b), direct(&tc, a, b), "({a}, {b})");
                }
            }
        }
    }

    #[test]
    fn active_features_round_trip_through_a_slice() {
        let tc = paper();
        let x = tc.encode(0.2, 0.9);
        assert_eq!(ActiveFeatures::from_slice(x.as_slice()), Some(x));
        assert_eq!(ActiveFeatures::from_slice(&[0; MAX_ACTIVE + 1]), None);
    }
}
