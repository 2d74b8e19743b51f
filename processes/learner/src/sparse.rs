//! Eligibility traces stored only where they are non-zero.
//!
//! With the paper's decays a trace entry lives a few dozen ticks after its feature was last
//! active (entries that decay to the threshold are dropped, see [`crate::traces`]), so of the
//! 491 entries only some 35-55 are non-zero. They are kept as a short dense list of
//! `(feature, W trace values)`: decaying them is one pass over contiguous memory, and the
//! weight updates touch only their features. The order of the list is immaterial: every entry
//! is updated on its own, so the arithmetic is that of the dense vectors, to the bit.

use serde::{Deserialize, Serialize};

/// `slot` of a feature whose traces are all zero.
const NOT_LIVE: u32 = u32::MAX;

/// `W` eligibility traces over the same features (1 for the critic's `e_v`, 2 for an actor's
/// `e_mu` and `e_sigma`), stored for the live features only.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SparseTraces<const W: usize> {
    num_features: usize,
    /// The feature of each live entry.
    features: Vec<u32>,
    /// The `W` trace values of each live entry, entry after entry.
    values: Vec<f64>,
    /// Per feature, its position in `features`, or [`NOT_LIVE`]; rebuilt from `features`
    /// after a restore, so state files do not carry it.
    #[serde(skip)]
    slot: Vec<u32>,
}

impl<const W: usize> SparseTraces<W> {
    /// All-zero traces over `num_features` features.
    pub fn new(num_features: usize) -> Self {
        Self {
            num_features,
            features: Vec::with_capacity(num_features),
            values: Vec::with_capacity(num_features * W),
            slot: vec![NOT_LIVE; num_features],
        }
    }

    /// How many features have a non-zero trace.
    pub fn len(&self) -> usize {
        self.features.len()
    }

    /// True if every trace is zero.
    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    /// Sets every trace to zero.
    pub fn clear(&mut self) {
        self.features.clear();
        self.values.clear();
        self.slot.clear();
        self.slot.resize(self.num_features, NOT_LIVE);
    }

    /// Trace `w` of `feature`.
    pub fn get(&self, feature: usize, w: usize) -> f64 {
        // A search rather than `slot`, which may not be rebuilt yet: this is for inspection.
        match self.features.iter().position(|f| *f as usize == feature) {
            Some(k) => self.values[k * W + w],
            None => 0.0,
        }
    }

    /// Trace `w` as a dense vector over all features.
    pub fn dense(&self, w: usize) -> Vec<f64> {
        let mut d = vec![0.0; self.num_features];
        for (f, e) in self.features.iter().zip(self.values.chunks_exact(W)) {
            d[*f as usize] = e[w];
        }
        d
    }

    /// Applies `decay` to every stored trace value (the decay of all entries, active or not),
    /// and rebuilds `slot` if this copy was just restored. Returns whether some value became
    /// zero, that is, whether [`SparseTraces::drop_zeros`] has anything to do.
    #[inline]
    pub(crate) fn decay_all(&mut self, decay: impl Fn(f64) -> f64) -> bool {
        self.restore_slots();
        let mut zero = false;
        for e in &mut self.values {
            *e = decay(*e);
            zero |= *e == 0.0;
        }
        zero
    }

    /// The traces of `feature`, made live (at zero) if they were not; after
    /// [`SparseTraces::decay_all`], which makes `slot` valid.
    #[inline]
    pub(crate) fn entry(&mut self, feature: u32) -> &mut [f64; W] {
        let k = match self.slot[feature as usize] {
            NOT_LIVE => {
                let k = self.features.len();
                self.slot[feature as usize] = k as u32;
                self.features.push(feature);
                self.values.extend_from_slice(&[0.0; W]);
                k
            }
            k => k as usize,
        };
        (&mut self.values[k * W..k * W + W]).try_into().expect("W values per entry")
    }

    /// Calls `f` with every live feature and its traces.
    #[inline]
    pub(crate) fn for_each(&self, mut f: impl FnMut(usize, &[f64; W])) {
        for (feature, e) in self.features.iter().zip(self.values.chunks_exact(W)) {
            f(*feature as usize, e.try_into().expect("W values per entry"));
        }
    }

    /// Forgets the entries whose traces have all become zero.
    #[inline]
    pub(crate) fn drop_zeros(&mut self) {
        let mut k = 0;
        while k < self.features.len() {
            if self.values[k * W..k * W + W].iter().all(|e| *e == 0.0) {
                self.swap_remove(k);
            } else {
                k += 1;
            }
        }
    }

    /// Removes entry `k`, moving the last entry into its place.
    fn swap_remove(&mut self, k: usize) {
        let last = self.features.len() - 1;
        self.slot[self.features[k] as usize] = NOT_LIVE;
        if k != last {
            let moved = self.features[last];
            self.features[k] = moved;
            self.slot[moved as usize] = k as u32;
            self.values.copy_within(last * W..last * W + W, k * W);
        }
        self.features.truncate(last);
        self.values.truncate(last * W);
    }

    /// Rebuilds `slot`, which a state file does not carry.
    #[inline]
    fn restore_slots(&mut self) {
        if self.slot.len() != self.num_features {
            self.slot = vec![NOT_LIVE; self.num_features];
            for (k, f) in self.features.iter().enumerate() {
                self.slot[*f as usize] = k as u32;
            }
        }
    }
}

/// Equal traces: the same live entries with the same values, in the same order (the lookup
/// table, which a restored copy has not rebuilt yet, does not count).
impl<const W: usize> PartialEq for SparseTraces<W> {
    fn eq(&self, other: &Self) -> bool {
        self.num_features == other.num_features
            && self.features == other.features
            && self.values == other.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_come_and_go_and_the_dense_view_follows() {
        let mut t = SparseTraces::<2>::new(10);
        *t.entry(3) = [1.0, 2.0];
        *t.entry(7) = [0.0, 5.0];
        t.entry(9)[0] = 4.0;
        assert_eq!((t.len(), t.get(3, 1), t.get(7, 0), t.get(9, 0), t.get(1, 0)), (3, 2.0, 0.0, 4.0, 0.0));
        *t.entry(3) = [0.0, 0.0];
        t.drop_zeros();
        assert_eq!(t.len(), 2);
        assert_eq!(t.dense(0), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0]);
        assert_eq!(t.dense(1)[7], 5.0);
        // The moved entry is still found by its feature.
        t.entry(9)[1] = 6.0;
        assert_eq!((t.len(), t.get(9, 1)), (2, 6.0));
    }

    #[test]
    fn a_restored_copy_finds_its_entries_again() {
        let mut t = SparseTraces::<1>::new(5);
        t.entry(2)[0] = 0.5;
        t.entry(4)[0] = 0.25;
        let mut r: SparseTraces<1> = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(r, t, "equal before its lookup table is rebuilt");
        assert!(!r.decay_all(|e| e), "nothing became zero");
        r.entry(4)[0] += 1.0;
        assert_eq!((r.len(), r.get(4, 0), r.get(2, 0)), (2, 1.25, 0.5));
    }
}
