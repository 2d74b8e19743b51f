//! The experiment's results: per condition the trials' MAEs and learner digests, and their
//! means and standard deviations (Figure 3), as `results.json` and as a terminal table.

use acrl_reward::RewardSource;
use serde::Serialize;

/// One trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialResult {
    /// Its seed.
    pub seed: u64,
    /// MAE over all steps, rad.
    pub mae_all: f64,
    /// MAE over the last 10k steps, rad.
    pub mae_last10k: f64,
    /// MAE over the last 5k steps, rad.
    pub mae_last5k: f64,
    /// SHA-256 of the final weights.
    pub learner_digest: String,
}

/// The three MAEs, for a mean or a standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MaeTriple {
    /// Over all steps.
    pub mae_all: f64,
    /// Over the last 10k.
    pub mae_last10k: f64,
    /// Over the last 5k.
    pub mae_last5k: f64,
}

/// One condition's trials with their mean and sample standard deviation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionResults {
    /// The trials, in seed order.
    pub trials: Vec<TrialResult>,
    /// Means over the trials.
    pub mean: MaeTriple,
    /// Sample standard deviations over the trials (0 for a single trial).
    pub sd: MaeTriple,
}

impl ConditionResults {
    /// Aggregates the trials.
    pub fn from_trials(trials: Vec<TrialResult>) -> Self {
        let n = trials.len().max(1) as f64;
        let col = |f: fn(&TrialResult) -> f64| -> (f64, f64) {
            let mean = trials.iter().map(f).sum::<f64>() / n;
            let var = if trials.len() > 1 {
                trials.iter().map(|t| (f(t) - mean).powi(2)).sum::<f64>() / (n - 1.0)
            } else {
                0.0
            };
            (mean, var.sqrt())
        };
        let (a, b, c) = (col(|t| t.mae_all), col(|t| t.mae_last10k), col(|t| t.mae_last5k));
        Self {
            mean: MaeTriple { mae_all: a.0, mae_last10k: b.0, mae_last5k: c.0 },
            sd: MaeTriple { mae_all: a.1, mae_last10k: b.1, mae_last5k: c.1 },
            trials,
        }
    }
}

/// Every condition's results, in the order they were run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Results {
    /// Ticks per trial.
    pub steps: u64,
    /// Condition name to its results.
    pub conditions: serde_json::Map<String, serde_json::Value>,
    #[serde(skip)]
    order: Vec<(RewardSource, ConditionResults)>,
}

impl Results {
    /// Empty results for trials of `steps` ticks.
    pub fn new(steps: u64) -> Self {
        Self { steps, conditions: serde_json::Map::new(), order: Vec::new() }
    }

    /// Adds a condition.
    pub fn insert(&mut self, source: RewardSource, r: ConditionResults) {
        let value = serde_json::to_value(&r).expect("plain data serializes");
        self.conditions.insert(source.name().to_string(), value);
        self.order.push((source, r));
    }

    /// The conditions in order.
    pub fn conditions(&self) -> &[(RewardSource, ConditionResults)] {
        &self.order
    }

    /// The results of one condition.
    pub fn get(&self, source: RewardSource) -> Option<&ConditionResults> {
        self.order.iter().find(|(s, _)| *s == source).map(|(_, r)| r)
    }

    /// `results.json`.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plain data serializes");
        s.push('\n');
        s
    }

    /// The Figure 3 table: mean ± sd of the three MAEs per condition.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<13} {:>6}  {:>17}  {:>17}  {:>17}\n",
            "condition", "trials", "MAE all", "MAE last 10k", "MAE last 5k"
        );
        for (source, r) in &self.order {
            let cell = |m: f64, sd: f64| format!("{m:.4} ± {sd:.4}");
            s += &format!(
                "{:<13} {:>6}  {:>17}  {:>17}  {:>17}\n",
                source.name(),
                r.trials.len(),
                cell(r.mean.mae_all, r.sd.mae_all),
                cell(r.mean.mae_last10k, r.sd.mae_last10k),
                cell(r.mean.mae_last5k, r.sd.mae_last5k),
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(seed: u64, m: f64) -> TrialResult {
        TrialResult { seed, mae_all: m, mae_last10k: m, mae_last5k: m, learner_digest: "x".into() }
    }

    #[test]
    fn mean_and_sample_sd() {
        let r = ConditionResults::from_trials(vec![trial(1, 1.0), trial(2, 3.0)]);
        assert_eq!(r.mean.mae_all, 2.0);
        assert!((r.sd.mae_all - 2f64.sqrt()).abs() < 1e-12);
        let one = ConditionResults::from_trials(vec![trial(1, 1.0)]);
        assert_eq!(one.sd.mae_last5k, 0.0);
    }

    #[test]
    fn json_keeps_the_condition_order_and_schema() {
        let mut r = Results::new(100);
        r.insert(RewardSource::Relative, ConditionResults::from_trials(vec![trial(1, 1.0)]));
        r.insert(RewardSource::Fixed, ConditionResults::from_trials(vec![trial(1, 2.0)]));
        let v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(v["steps"], 100);
        let names: Vec<&String> = v["conditions"].as_object().unwrap().keys().collect();
        assert_eq!(names, ["relative", "fixed"]);
        assert_eq!(v["conditions"]["fixed"]["trials"][0]["learner_digest"], "x");
        assert_eq!(v["conditions"]["fixed"]["mean"]["mae_last5k"], 2.0);
    }
}
