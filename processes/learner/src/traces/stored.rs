//! How traced weights are written to a state file: `u` of every feature, and the scaled traces
//! of the live features only (every other feature's are exactly 0), so a state holds about as
//! many values as the plain weights.

use super::{Entry, TracedWeights};
use serde::de::Error;
use serde::ser::{SerializeSeq, SerializeStruct};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The stored form, field for field in the order they are written.
#[derive(Deserialize)]
#[serde(rename = "TracedWeights", deny_unknown_fields)]
struct Stored {
    /// `u`, `W` values per feature.
    u: Vec<f64>,
    live: Vec<u32>,
    /// The scaled traces of the live features, `W` values each, in the order of `live`.
    live_e: Vec<f64>,
    d: Vec<f64>,
    c: f64,
    since_fold: u32,
    threshold: f64,
}

/// `len` values from `values()`, written as a sequence without collecting them first.
struct Values<F>(usize, F);

impl<F: Fn() -> I, I: Iterator<Item = f64>> Serialize for Values<F> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0))?;
        for v in (self.1)() {
            seq.serialize_element(&v)?;
        }
        seq.end()
    }
}

impl<const W: usize> Serialize for TracedWeights<W> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let features = &self.features;
        let mut st = s.serialize_struct("TracedWeights", 7)?;
        st.serialize_field("u", &Values(features.len() * W, || features.iter().flat_map(|f| f.u)))?;
        st.serialize_field("live", &self.live)?;
        let live_e = || self.live.iter().flat_map(|&i| features[i as usize].scaled_e);
        st.serialize_field("live_e", &Values(self.live.len() * W, live_e))?;
        st.serialize_field("d", &self.d[..])?;
        st.serialize_field("c", &self.c)?;
        st.serialize_field("since_fold", &self.since_fold)?;
        st.serialize_field("threshold", &self.threshold)?;
        st.end()
    }
}

impl<'de, const W: usize> Deserialize<'de> for TracedWeights<W> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Stored::deserialize(d)?;
        if s.u.len() % W != 0 || s.live_e.len() != s.live.len() * W {
            return Err(D::Error::custom(format!(
                "{} weights and {} traces of {} live features are not groups of {W}",
                s.u.len(),
                s.live_e.len(),
                s.live.len()
            )));
        }
        let mut features: Vec<Entry<W>> =
            s.u.chunks_exact(W)
                .map(|u| Entry { u: u.try_into().expect("W values"), ..Entry::ZERO })
                .collect();
        for (&i, e) in s.live.iter().zip(s.live_e.chunks_exact(W)) {
            let n = features.len();
            let f = features
                .get_mut(i as usize)
                .ok_or_else(|| D::Error::custom(format!("live feature {i} is not below the {n} features")))?;
            if f.live {
                return Err(D::Error::custom(format!("feature {i} is listed live twice")));
            }
            f.live = true;
            f.scaled_e = e.try_into().expect("W values");
        }
        let d: [f64; W] = s.d.try_into().map_err(|d: Vec<f64>| {
            D::Error::custom(format!("{} step sums where {W} are expected", d.len()))
        })?;
        Ok(Self {
            features,
            d,
            c: s.c,
            // What `decay` and the fold set it to.
            inv_c: 1.0 / s.c,
            since_fold: s.since_fold,
            live: s.live,
            threshold: s.threshold,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_features::ActiveFeatures;

    fn ticked() -> TracedWeights<2> {
        let mut t = TracedWeights::<2>::new(6, 1e-8);
        t.decay(0.5);
        t.add(&ActiveFeatures::from_slice(&[1, 4]).unwrap(), [0.25, -1.0]);
        t.step([0.5, 0.125]);
        t
    }

    #[test]
    fn only_the_live_traces_are_written_and_read_back() {
        let t = ticked();
        let json: serde_json::Value = serde_json::to_value(&t).unwrap();
        assert_eq!(json["u"].as_array().unwrap().len(), 12);
        assert_eq!(json["live"], serde_json::json!([1, 4]));
        assert_eq!(json["live_e"].as_array().unwrap().len(), 4);
        let back: TracedWeights<2> = serde_json::from_value(json).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn a_damaged_state_is_refused_with_what_is_wrong() {
        let json = serde_json::to_value(ticked()).unwrap();
        let refused = |field: &str, value: serde_json::Value| {
            let mut bad = json.clone();
            bad[field] = value;
            serde_json::from_value::<TracedWeights<2>>(bad).unwrap_err().to_string()
        };
        assert!(refused("live", serde_json::json!([1, 9])).contains("live feature 9"));
        assert!(refused("live", serde_json::json!([4, 4])).contains("listed live twice"));
        assert!(refused("live_e", serde_json::json!([1.0])).contains("not groups of 2"));
        assert!(refused("d", serde_json::json!([1.0])).contains("1 step sums"));
    }
}
