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
    /// With several joints, what is tile-coded: each joint's `<theta_j, s_emg_j>` on its own,
    /// or the whole arm's state at once (see [`crate::StateCoder`]). One joint: the same.
    #[serde(default)]
    pub state: StateLayout,
    /// The most features a whole-state coding may have: past it, each tiling's tiles are
    /// hashed into its share of this many (see [`crate::WholeTiles`]).
    #[serde(default = "default_max_features")]
    pub max_features: usize,
}

/// What the features of a state with several joints code.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum StateLayout {
    /// One block of features per joint, of `<theta_j, s_emg_j>` (Pilarski et al.'s two-joint
    /// experiment runs one tile-coding agent per joint).
    #[default]
    #[serde(rename = "per_joint")]
    PerJoint,
    /// One block over every joint's angle and EMG signal (the authors' two-joint code codes
    /// both angles and the EMG in one state).
    #[serde(rename = "whole")]
    Whole,
}

/// The bound of [`TileParams::max_features`] unless configured: 16,384 features.
pub const DEFAULT_MAX_FEATURES: usize = 16_384;

fn default_max_features() -> usize {
    DEFAULT_MAX_FEATURES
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
    /// A bound on the whole state's features below one per tiling, or past 32-bit indices.
    MaxFeatures { max: usize, rows: usize },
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
            Self::MaxFeatures { max, rows } => {
                write!(f, "max_features = {max} must be at least one per tiling ({rows}) and below 2^32")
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
        Self {
            tilings: 5,
            resolutions: vec![3, 5, 8],
            baseline: true,
            state: StateLayout::PerJoint,
            max_features: DEFAULT_MAX_FEATURES,
        }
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
        if self.max_features < active || self.max_features > u32::MAX as usize {
            return Err(TileParamsError::MaxFeatures { max: self.max_features, rows: active });
        }
        Ok(())
    }
}

/// The indices of the active (value 1) features of `x(s)`, in a fixed-size array.
///
/// Every index is distinct and below [`TileCoder::num_features`]; the order is fixed (resolution
/// level, then tiling, then the baseline), so sums over them are reproducible to the bit.
///
/// The set knows its largest index, so that a user of the indices checks them against its own
/// length once rather than at every index (see [`ActiveFeatures::end`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "Vec<u32>", try_from = "Vec<u32>")]
pub struct ActiveFeatures {
    len: u8,
    /// The largest of the indices, 0 for an empty set.
    largest: u32,
    indices: [u32; MAX_ACTIVE],
}

impl ActiveFeatures {
    /// An empty set, to be filled with [`ActiveFeatures::push`].
    pub const EMPTY: Self = Self { len: 0, largest: 0, indices: [0; MAX_ACTIVE] };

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

    /// One past the largest index, 0 for an empty set: every index is below it, so a vector of
    /// at least this length can be indexed by every index unchecked.
    #[inline]
    pub fn end(&self) -> usize {
        if self.len == 0 { 0 } else { self.largest as usize + 1 }
    }

    /// Appends an index; panics only past [`MAX_ACTIVE`], which validated parameters rule out.
    pub fn push(&mut self, index: u32) {
        self.indices[usize::from(self.len)] = index;
        self.len += 1;
        self.largest = self.largest.max(index);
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

impl From<ActiveFeatures> for Vec<u32> {
    fn from(x: ActiveFeatures) -> Self {
        x.as_slice().to_vec()
    }
}

/// Why indices carried in a message or a state file make no [`ActiveFeatures`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ActiveFeaturesError {
    /// More indices than the set has room for.
    #[error("{count} active features exceed the limit of {max}", max = MAX_ACTIVE)]
    TooMany {
        /// The indices given.
        count: usize,
    },
}

impl TryFrom<Vec<u32>> for ActiveFeatures {
    type Error = ActiveFeaturesError;

    fn try_from(indices: Vec<u32>) -> Result<Self, ActiveFeaturesError> {
        Self::from_slice(&indices).ok_or(ActiveFeaturesError::TooMany { count: indices.len() })
    }
}

/// One tiling: `n` tiles per dimension, its offset (in tile widths, per dimension) and its
/// first index.
#[derive(Debug, Clone, Copy)]
struct Tiling {
    n: u32,
    offset: [f64; 2],
    base: u32,
}

/// The tilings of the parameters, level by level. Each tiling has exactly `n^2` tiles, as the
/// paper's feature count requires; our choice where the paper is silent: tiling `t` of `N_T`
/// is shifted by `t/N_T` of a tile width along `theta` and `3t/N_T` (mod 1) along `s_emg`
/// (asymmetric offsets, so that tilings do not all line up on the diagonal), and a shifted
/// tiling's edge tiles absorb the overhang, so 0 and 1 fall inside the first and last tile.
fn tilings(params: &TileParams) -> impl Iterator<Item = Tiling> + '_ {
    let nt = params.tilings;
    let mut base = 0u32;
    params.resolutions.iter().flat_map(move |&n| (0..nt).map(move |t| (n, t))).map(move |(n, t)| {
        let offset = [(t % nt) as f64 / nt as f64, ((3 * t) % nt) as f64 / nt as f64];
        let tiling = Tiling { n: n as u32, offset, base };
        // Validated parameters have fewer than 2^32 features.
        base += (n * n) as u32;
        tiling
    })
}

/// The coder's rows, one per active feature, as columns: the loop over a state's rows then
/// reads each column contiguously and codes several rows at once, with the same operations per
/// row as one at a time.
///
/// A row is a tiling, or the baseline unit as a row that always picks its one tile (`n = 0`,
/// no offset, base the unit's index).
#[derive(Debug, Clone)]
struct Rows {
    /// `n` and `n - 1` as floats.
    n: [f64; MAX_ACTIVE],
    last: [f64; MAX_ACTIVE],
    offset: [[f64; MAX_ACTIVE]; 2],
    resolution: [u32; MAX_ACTIVE],
    base: [u32; MAX_ACTIVE],
    len: usize,
}

/// The tile coder `x(s)` of Section 4.
#[derive(Debug, Clone)]
pub struct TileCoder {
    /// The tilings, then the baseline, in their order in [`ActiveFeatures`].
    rows: Rows,
    num_features: usize,
}

impl TileCoder {
    /// Builds the tilings (see [`tilings`]).
    pub fn new(params: &TileParams) -> Result<Self, TileParamsError> {
        params.validate()?;
        let mut all: Vec<Tiling> = tilings(params).collect();
        let end = all.last().map_or(0, |t| t.base + t.n * t.n);
        if params.baseline {
            all.push(Tiling { n: 0, offset: [0.0; 2], base: end });
        }
        let mut rows = Rows {
            n: [0.0; MAX_ACTIVE],
            last: [0.0; MAX_ACTIVE],
            offset: [[0.0; MAX_ACTIVE]; 2],
            resolution: [0; MAX_ACTIVE],
            base: [0; MAX_ACTIVE],
            len: all.len(),
        };
        for (r, t) in all.iter().enumerate() {
            rows.n[r] = f64::from(t.n);
            rows.last[r] = f64::from(t.n.saturating_sub(1));
            rows.offset[0][r] = t.offset[0];
            rows.offset[1][r] = t.offset[1];
            rows.resolution[r] = t.n;
            rows.base[r] = t.base;
        }
        Ok(Self { rows, num_features: end as usize + usize::from(params.baseline) })
    }

    /// The length of `x(s)` (491 for the paper's parameters).
    pub fn num_features(&self) -> usize {
        self.num_features
    }

    /// The number of active features `m` (16 for the paper's parameters).
    pub fn num_active(&self) -> usize {
        self.rows.len
    }

    /// The active features of the normalized state `(theta, s_emg)`, each in [0, 1]
    /// (values outside are clamped).
    pub fn encode(&self, theta: f64, s_emg: f64) -> ActiveFeatures {
        let u = [clamp01(theta), clamp01(s_emg)];
        let rows = &self.rows;
        // Built in the place it is returned to, not copied there.
        let mut x = ActiveFeatures { len: rows.len as u8, largest: 0, indices: [0; MAX_ACTIVE] };
        let mut largest = 0;
        // Validated parameters have at most `MAX_ACTIVE` rows; the `min` tells the compiler so.
        for r in 0..rows.len.min(MAX_ACTIVE) {
            // floor(u n + offset) lies in [0, n]; the last tile also takes what is past it.
            // With u clamped the sum is never NaN, so a comparison does for `f64::min`.
            let cell = |d: usize| {
                let v = u[d] * rows.n[r] + rows.offset[d][r];
                let v = if v < rows.last[r] { v } else { rows.last[r] };
                // SAFETY: `u` is in [0, 1] and the offset in [0, 1), so `v` is finite and in
                // [0, n - 1] after the comparison, below 2^16 as validated parameters have fewer
                // than 2^32 features; the conversion truncates it exactly, where the checked
                // cast would clamp it again. Signed, as AVX2 converts four signed values at
                // once and no unsigned ones.
                unsafe { v.to_int_unchecked::<i32>() as u32 }
            };
            x.indices[r] = rows.base[r] + cell(1) * rows.resolution[r] + cell(0);
            largest = largest.max(x.indices[r]);
        }
        x.largest = largest;
        x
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
                for (k, tiling) in tilings(&TileParams::paper()).enumerate() {
                    let lo = tiling.base;
                    let hi = lo + tiling.n * tiling.n;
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
        let p = TileParams { tilings: 1, resolutions: vec![65_536], baseline: false, ..TileParams::paper() };
        assert_eq!(TileCoder::new(&p).unwrap_err(), TileParamsError::TooManyFeatures { features: 1 << 32 });
    }

    #[test]
    fn encode_gives_the_indices_of_the_direct_formula() {
        // The formula as written in the paper's terms, with `f64::min` and one push per tiling.
        let direct = |params: &TileParams, theta: f64, s_emg: f64| {
            let u = [clamp01(theta), clamp01(s_emg)];
            let mut active = ActiveFeatures::EMPTY;
            let mut end = 0;
            for t in tilings(params) {
                let n = f64::from(t.n);
                let cell = |d: usize| (u[d] * n + t.offset[d]).min(n - 1.0) as u32;
                active.push(t.base + cell(1) * t.n + cell(0));
                end = t.base + t.n * t.n;
            }
            if params.baseline {
                active.push(end);
            }
            active
        };
        let other =
            TileParams { tilings: 3, resolutions: vec![1, 4, 7], baseline: false, ..TileParams::paper() };
        // Every tile edge of every tiling of both (multiples of 1/120 and of 1/84) and between.
        let steps = 120 * 7 * 2;
        let edges = [-0.5, -0.0, f64::NAN, f64::INFINITY, 1.0 + f64::EPSILON, 1.0 - f64::EPSILON / 2.0];
        let grid = (0..=steps).map(|a| a as f64 / steps as f64).chain(edges);
        let values: Vec<f64> = grid.collect();
        let with_baseline = TileParams { baseline: true, ..other.clone() };
        for params in [TileParams::paper(), other, with_baseline] {
            let tc = TileCoder::new(&params).unwrap();
            for &a in &values {
                for &b in &values {
                    assert_eq!(tc.encode(a, b), direct(&params, a, b), "({a}, {b})");
                }
            }
        }
    }

    #[test]
    fn active_features_round_trip_through_a_slice_and_serde() {
        let tc = paper();
        let x = tc.encode(0.2, 0.9);
        assert_eq!(ActiveFeatures::from_slice(x.as_slice()), Some(x));
        assert_eq!(ActiveFeatures::from_slice(&[0; MAX_ACTIVE + 1]), None);
        let json = serde_json::to_string(&x).unwrap();
        assert_eq!(serde_json::from_str::<ActiveFeatures>(&json).unwrap(), x);
        let too_many = serde_json::to_string(&vec![0u32; MAX_ACTIVE + 1]).unwrap();
        assert!(
            serde_json::from_str::<ActiveFeatures>(&too_many).unwrap_err().to_string().contains("exceed")
        );
        let e = ActiveFeatures::try_from(vec![0; MAX_ACTIVE + 1]).unwrap_err();
        assert_eq!(e.to_string(), "33 active features exceed the limit of 32");
    }

    #[test]
    fn every_index_is_below_the_end() {
        let tc = paper();
        for (a, b) in [(0.0, 0.0), (0.3, 0.7), (1.0, 1.0)] {
            let x = tc.encode(a, b);
            assert_eq!(x.end(), *x.as_slice().iter().max().unwrap() as usize + 1);
            assert_eq!(x.end(), 491, "the baseline is the last feature");
        }
        assert_eq!(ActiveFeatures::EMPTY.end(), 0);
        assert_eq!(ActiveFeatures::from_slice(&[7, 2, 30]).unwrap().end(), 31);
    }
}
