//! How the human's key presses reach the learner: the paper's decayed trace in the reward, or,
//! not in the paper, credit over a history window (Knox and Stone's linear credit assignment,
//! which the paper names as the remedy it did not try), shaping, or `H`, a model of the presses
//! ([`crate::model`]), combined with the environment's reward as TAMER+RL combines them.
//!
//! The paper's decayed trace (Section 4) makes a press a one-tick reward 0.2 to 0.8 s after the
//! moment the teacher judged, while the actor's traces (`lambda_w = 0.3`) reach about two ticks
//! back: the press is credited to the actions that happened to come just before it arrived. In
//! [`HumanCredit::Window`] the learner keeps the last ticks' features and actions and credits
//! each press to the actions of the ticks a person reacting within that delay had seen.

use crate::actor::Actor;
use crate::policy::JointAction;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// How the learner credits the human's presses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum HumanCredit {
    /// Section 4: the presses reach the learner in its reward, as the decayed trace
    /// `r(t+1) = 0.01 r(t) + r_h`, and line 7's `delta` carries them.
    #[default]
    #[serde(rename = "trace")]
    Trace,
    /// Each tick's presses `r_h` are spread over the actions of the reaction-delay window
    /// ([`CreditWindow`]); the TD update takes the environment's reward only.
    #[serde(rename = "window")]
    Window,
    /// Potential-based shaping (Ng et al.; the potential learned, as Harutyunyan et al. do):
    /// a second TD critic learns `phi`, the value of the presses `r_h`, and line 7 takes the
    /// environment's reward plus `gamma phi(s') - phi(s)`, which leaves the task's optimal
    /// policy as it is however inconsistent the presses.
    #[serde(rename = "shaping")]
    Shaping,
    /// Potential-based advice (Harutyunyan et al. 2015): a potential over state and action,
    /// `Phi(s, a)`, learned by expected SARSA as the value of `-r_h`, and line 7 takes the
    /// environment's reward plus `gamma Phi(s', mu') - Phi(s, a)`, whose expectation is the
    /// presses: unlike `phi(s)` it says which action was good ([`crate::model::Advice`]).
    #[serde(rename = "advice")]
    Advice,
    /// TAMER+RL's reward shaping: line 7 takes `r + beta H(s, a)`, `H` learned from the
    /// presses credited over the window, `beta` decaying.
    #[serde(rename = "model-shaping")]
    ModelShaping,
    /// TAMER+RL's Q-augmentation, for a state critic: the actors' `delta` gets
    /// `beta (H(s, a) - H(s, mu))`, what `H` adds to the value of the action taken over the
    /// policy's; the critic learns the environment's value alone.
    #[serde(rename = "model-augment")]
    ModelAugment,
    /// TAMER+RL's action biasing: where `H` is sure, the policy's mean is moved toward `H`'s
    /// best action, `mu + beta (a_H - mu)`, before the action is drawn.
    #[serde(rename = "model-bias")]
    ModelBias,
    /// TAMER+RL's control sharing: where `H` is sure, `H`'s best action is taken with
    /// probability `beta`, else the policy's.
    #[serde(rename = "model-control")]
    ModelControl,
}

/// What window credit subtracts from a press before it stands for `delta` at a tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum WindowBaseline {
    /// The raw press.
    #[default]
    #[serde(rename = "none")]
    None,
    /// `H(s_j, mu_j)`, the press `H` expects at that tick's state for the policy's mean: the
    /// credit is then an advantage, as the TD error is, where the raw press adds its average
    /// to every action. (The critic's value estimates the environment's return, not a press.)
    #[serde(rename = "model")]
    Model,
}

impl WindowBaseline {
    /// The name used in configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Model => "model",
        }
    }
}

/// A credit name that is none of [`HumanCredit::ALL`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownCredit(pub String);

impl std::fmt::Display for UnknownCredit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = HumanCredit::ALL.iter().map(|c| c.name()).collect();
        write!(f, "unknown human credit '{}' (expected one of: {})", self.0, names.join(", "))
    }
}

impl std::error::Error for UnknownCredit {}

impl HumanCredit {
    /// Every kind, the paper's first.
    pub const ALL: [Self; 8] = [
        Self::Trace,
        Self::Window,
        Self::Shaping,
        Self::Advice,
        Self::ModelShaping,
        Self::ModelAugment,
        Self::ModelBias,
        Self::ModelControl,
    ];

    /// The name used in configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trace => "trace",
            Self::Window => "window",
            Self::Shaping => "shaping",
            Self::Advice => "advice",
            Self::ModelShaping => "model-shaping",
            Self::ModelAugment => "model-augment",
            Self::ModelBias => "model-bias",
            Self::ModelControl => "model-control",
        }
    }

    /// Whether it combines `H` with the environment's reward.
    pub fn uses_model(self) -> bool {
        matches!(self, Self::ModelShaping | Self::ModelAugment | Self::ModelBias | Self::ModelControl)
    }

    /// A tick's reward `total = env + human`, which carries `presses` presses, divided
    /// between what the learner takes: `(reward for the TD update, r_h)`. With the trace the
    /// human part is already in the reward and nothing is credited: `r_h` is only for `H`,
    /// the human part of a tick that carries presses (the press, and 1% of the trace before
    /// it); with the other credits `human` is the tick's raw presses and the TD update takes
    /// the environment's part (shaping, advice and `H` add their own terms to it).
    pub fn split(self, total: f64, env: f64, human: f64, presses: u32) -> (f64, f64) {
        match self {
            Self::Trace => (total, if presses > 0 { human } else { 0.0 }),
            _ => (env, human),
        }
    }
}

impl std::str::FromStr for HumanCredit {
    type Err = UnknownCredit;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| UnknownCredit(s.to_string()))
    }
}

impl std::fmt::Display for HumanCredit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The features and actions of the last `max_ticks + span` ticks, and the credit of a press to
/// those a reaction delay of `min_ticks` to `max_ticks` points at.
///
/// A press due at tick `k` was judged at a tick `s` in `[k - max_ticks, k - min_ticks]`, each
/// equally likely (a uniform reaction delay); the arm seen at `s` showed the motion of the
/// `span` actions taken at `s - span` to `s - 1`, so the press credits the actions of the ticks
/// `k - d - 1 - j` for `d` in `[min_ticks, max_ticks]` and `j` in `[0, span)`, each pair with
/// the weight `1 / (D span)`, `D = max_ticks - min_ticks + 1`: a tick `b + 1` back gets the
/// weight of the pairs with `d + j = b`. With a span of one action that is `c = 1 / D` for each
/// tick of the delay window. Ticks not yet held (after the start or an interruption) are
/// skipped, their weight not given to the others.
///
/// The ring is allocated whole at the start, so a tick allocates nothing and the state file,
/// sized from the learner's first state, has room for the full window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StoredWindow")]
pub struct CreditWindow {
    min_ticks: usize,
    max_ticks: usize,
    /// The actions one press judges, at least 1.
    span: usize,
    joints: usize,
    /// `x(s)` of each held tick, tick `t` at `t % (max_ticks + span)`.
    x: Vec<ActiveFeatures>,
    /// The actions selected at each held tick, `joints` per tick, in the order of `x`.
    actions: Vec<JointAction>,
    /// Ticks pushed since the start or the last [`CreditWindow::clear`].
    pushed: u64,
}

/// The stored form of a [`CreditWindow`], checked as it is read.
#[derive(Deserialize)]
#[serde(rename = "CreditWindow", deny_unknown_fields)]
struct StoredWindow {
    min_ticks: usize,
    max_ticks: usize,
    span: usize,
    joints: usize,
    x: Vec<ActiveFeatures>,
    actions: Vec<JointAction>,
    pushed: u64,
}

/// Why a stored credit window is refused: its sizes do not agree with what it holds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CreditWindowError {
    /// `max_ticks + span` is past `usize`.
    #[error("the window's length overflows")]
    Overflow {
        /// The longest delay, ticks.
        max_ticks: usize,
        /// The actions a press judges.
        span: usize,
    },
    /// Delays, span or joints that no window has, or that do not match the states and
    /// actions held.
    #[error(
        "a credit window of {min_ticks}..={max_ticks} ticks and a span of {span} for {joints} joints cannot hold {states} states and {actions} actions"
    )]
    Inconsistent {
        /// The shortest delay, ticks.
        min_ticks: usize,
        /// The longest delay, ticks.
        max_ticks: usize,
        /// The actions a press judges.
        span: usize,
        /// The joints.
        joints: usize,
        /// The states held.
        states: usize,
        /// The actions held.
        actions: usize,
    },
}

impl TryFrom<StoredWindow> for CreditWindow {
    type Error = CreditWindowError;

    fn try_from(s: StoredWindow) -> Result<Self, CreditWindowError> {
        let (max_ticks, span) = (s.max_ticks, s.span);
        let len = max_ticks.checked_add(span).ok_or(CreditWindowError::Overflow { max_ticks, span })?;
        if s.min_ticks > s.max_ticks
            || s.span == 0
            || s.joints == 0
            || s.x.len() != len
            || s.actions.len() != len * s.joints
        {
            return Err(CreditWindowError::Inconsistent {
                min_ticks: s.min_ticks,
                max_ticks: s.max_ticks,
                span: s.span,
                joints: s.joints,
                states: s.x.len(),
                actions: s.actions.len(),
            });
        }
        let StoredWindow { min_ticks, max_ticks, span, joints, x, actions, pushed } = s;
        Ok(Self { min_ticks, max_ticks, span, joints, x, actions, pushed })
    }
}

impl CreditWindow {
    /// An empty window for reaction delays of `min_ticks` to `max_ticks` (at least
    /// `min_ticks`), for `joints` joints (at least 1), a press judging one action.
    pub fn new(min_ticks: usize, max_ticks: usize, joints: usize) -> Self {
        Self::with_span(min_ticks, max_ticks, 1, joints)
    }

    /// The same, a press judging the motion of `span` actions (at least 1).
    pub fn with_span(min_ticks: usize, max_ticks: usize, span: usize, joints: usize) -> Self {
        let (max_ticks, span, joints) = (max_ticks.max(min_ticks), span.max(1), joints.max(1));
        let none = JointAction { a: 0.0, mu: 0.0, sigma: 0.0 };
        Self {
            min_ticks,
            max_ticks,
            span,
            joints,
            x: vec![ActiveFeatures::EMPTY; max_ticks + span],
            actions: vec![none; (max_ticks + span) * joints],
            pushed: 0,
        }
    }

    /// The window for reaction delays of `min_s` to `max_s` seconds and a span of motion of
    /// `span_s` seconds at `rate_hz` ticks per second: `round(s * rate_hz)` ticks each, the
    /// span at least one action.
    pub fn from_delays(min_s: f64, max_s: f64, span_s: f64, rate_hz: f64, joints: usize) -> Self {
        // `as` saturates: a NaN or negative product is 0 ticks.
        let ticks = |s: f64| (s * rate_hz).round() as usize;
        Self::with_span(ticks(min_s), ticks(max_s), ticks(span_s), joints)
    }

    /// The shortest reaction delay credited, in ticks.
    pub fn min_ticks(&self) -> usize {
        self.min_ticks
    }

    /// The longest reaction delay credited, in ticks.
    pub fn max_ticks(&self) -> usize {
        self.max_ticks
    }

    /// The actions a press judges.
    pub fn span(&self) -> usize {
        self.span
    }

    /// How many ticks are held: those pushed since the start or the last clear, up to
    /// `max_ticks + span`.
    pub fn len(&self) -> usize {
        self.pushed.min(self.x.len() as u64) as usize
    }

    /// True if no tick is held.
    pub fn is_empty(&self) -> bool {
        self.pushed == 0
    }

    /// The weight `c` of each credited tick with a span of one action.
    pub fn weight(&self) -> f64 {
        self.weight_back(self.min_ticks)
    }

    /// The weight of the tick `back + 1` before the press's: the share of (delay, action of
    /// the span) pairs that point at it.
    fn weight_back(&self, back: usize) -> f64 {
        let delays = self.max_ticks - self.min_ticks + 1;
        let low = (back + 1).saturating_sub(self.span).max(self.min_ticks);
        let pairs = (back.min(self.max_ticks) + 1).saturating_sub(low);
        pairs as f64 / (delays * self.span) as f64
    }

    /// Records the tick just stepped: its state `x(s)` and the actions selected there.
    pub fn push(&mut self, x: &ActiveFeatures, actions: &[JointAction]) {
        let slot = (self.pushed % self.x.len() as u64) as usize;
        self.x[slot] = *x;
        let held = &mut self.actions[slot * self.joints..(slot + 1) * self.joints];
        for (held, a) in held.iter_mut().zip(actions) {
            *held = *a;
        }
        self.pushed += 1;
    }

    /// Forgets every tick, so that no press is credited across a gap in the ticks.
    pub fn clear(&mut self) {
        self.pushed = 0;
    }

    /// The tick `back` ticks before the newest held (0: the newest), if it is held.
    fn back(&self, back: usize) -> Option<(&ActiveFeatures, &[JointAction])> {
        if back >= self.len() {
            return None;
        }
        let slot = ((self.pushed - 1 - back as u64) % self.x.len() as u64) as usize;
        Some((&self.x[slot], &self.actions[slot * self.joints..(slot + 1) * self.joints]))
    }

    /// The held ticks a press due at the tick about to be stepped is credited to, with their
    /// weights, nearest first.
    pub fn credited(&self) -> impl Iterator<Item = (f64, &ActiveFeatures, &[JointAction])> + '_ {
        // The newest held tick is k - 1: tick k - b - 1 is `b` back.
        (self.min_ticks..self.max_ticks + self.span)
            .map_while(|b| self.back(b).map(|(x, acts)| (self.weight_back(b), x, acts)))
    }

    /// Credits presses of total value `r_h`, due at the tick about to be stepped, to the held
    /// ticks the window points at: for each such tick `j` and each joint, lines 11 and 13 of
    /// Algorithm 1 without traces, with `c_j (r_h - b_j)` standing for `delta`:
    /// `w_mu <- w_mu + alpha_mu c_j (r_h - b_j) (a_j - mu_j) x(s_j)` and
    /// `w_sigma <- w_sigma + alpha_sigma c_j (r_h - b_j) [(a_j - mu_j)^2 - sigma_j^2] x(s_j)`,
    /// `b_j = baseline(x(s_j), actions_j)` (0 for the raw press). `alpha_mu` and `alpha_sigma`
    /// are the step sizes after the division by `m`.
    pub fn credit(
        &self,
        r_h: f64,
        alpha_mu: f64,
        alpha_sigma: f64,
        actors: &mut [Actor],
        baseline: impl Fn(&ActiveFeatures, &[JointAction]) -> f64,
    ) {
        for (c, x, actions) in self.credited() {
            let c_r_h = c * (r_h - baseline(x, actions));
            let (step_mu, step_sigma) = (alpha_mu * c_r_h, alpha_sigma * c_r_h);
            for (actor, act) in actors.iter_mut().zip(actions) {
                actor.credit(x, act.a, act.mu, act.sigma, step_mu, step_sigma);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::SigmaBounds;

    fn x_of(t: u32) -> ActiveFeatures {
        ActiveFeatures::from_slice(&[2 * t, 2 * t + 1]).unwrap()
    }

    fn act(t: u32) -> JointAction {
        let t = f64::from(t);
        JointAction { a: 0.1 * t, mu: 0.05 * t - 0.2, sigma: 0.5 + 0.01 * t }
    }

    #[test]
    fn names_parse_and_split_as_documented() {
        for c in HumanCredit::ALL {
            assert_eq!(c.to_string().parse::<HumanCredit>(), Ok(c));
        }
        assert_eq!(HumanCredit::default(), HumanCredit::Trace, "the paper's");
        assert_eq!("windows".parse::<HumanCredit>(), Err(UnknownCredit("windows".into())));
        assert_eq!(HumanCredit::Trace.split(0.5, -0.5, 1.0, 1), (0.5, 1.0), "for H");
        assert_eq!(HumanCredit::Trace.split(-0.49, -0.5, 0.01, 0), (-0.49, 0.0), "no press, no label");
        assert_eq!(HumanCredit::Window.split(0.5, -0.5, 1.0, 1), (-0.5, 1.0));
    }

    #[test]
    fn delays_become_ticks_at_the_rate() {
        let w = CreditWindow::from_delays(0.2, 0.8, 0.0, 33.0, 1);
        assert_eq!((w.min_ticks(), w.max_ticks(), w.span(), w.weight()), (7, 26, 1, 1.0 / 20.0));
        assert_eq!((w.len(), w.x.len()), (0, 27));
        let w = CreditWindow::from_delays(0.2, 0.8, 0.5, 33.0, 1);
        assert_eq!((w.span(), w.x.len()), (17, 26 + 17), "0.5 s of motion at 33 Hz");
    }

    #[test]
    fn a_press_credits_only_the_ticks_of_the_window() {
        // Delays of 2 to 4 ticks: a press at tick 10 credits the actions of ticks 7, 6 and 5.
        let mut w = CreditWindow::new(2, 4, 1);
        for t in 0..10 {
            w.push(&x_of(t), &[act(t)]);
        }
        let mut actors = vec![Actor::new(40, 0.0)];
        let (alpha_mu, alpha_sigma, r_h) = (0.005 / 2.0, 0.004 / 2.0, -0.5);
        w.credit(r_h, alpha_mu, alpha_sigma, &mut actors, |_, _| 0.0);
        let (w_mu, w_sigma) = (actors[0].w_mu(), actors[0].w_sigma());
        let c = 1.0 / 3.0;
        for t in 0..10u32 {
            let j = act(t);
            let credited = (5..=7).contains(&t);
            let want_mu = if credited { alpha_mu * (c * r_h) * (j.a - j.mu) } else { 0.0 };
            let g = (j.a - j.mu) * (j.a - j.mu) - j.sigma * j.sigma;
            let want_sigma = if credited { alpha_sigma * (c * r_h) * g } else { 0.0 };
            for &i in x_of(t).as_slice() {
                assert_eq!(w_mu[i as usize], want_mu, "w_mu of tick {t}");
                assert_eq!(w_sigma[i as usize], want_sigma, "w_sigma of tick {t}");
            }
        }
        // No trace was touched.
        assert_eq!(actors[0].live_traces(), 0);
        let bounds = SigmaBounds::new(0.01, 10.0);
        assert_eq!(
            actors[0].policy(&x_of(6), &bounds).0,
            2.0 * alpha_mu * (c * r_h) * (act(6).a - act(6).mu)
        );
    }

    #[test]
    fn ticks_not_yet_held_are_skipped_without_reweighting() {
        // Two ticks held: of the window 1..=3 back, only tick 0 (1 back) is held.
        let mut w = CreditWindow::new(1, 3, 1);
        w.push(&x_of(0), &[act(0)]);
        w.push(&x_of(1), &[act(1)]);
        let mut actors = vec![Actor::new(10, 0.0)];
        w.credit(1.0, 1.0, 1.0, &mut actors, |_, _| 0.0);
        let w_mu = actors[0].w_mu();
        assert_eq!(w_mu[0], (1.0 / 3.0) * (act(0).a - act(0).mu), "a third, not the whole press");
        assert!(w_mu[2..].iter().all(|&v| v == 0.0), "tick 1 is 0 back: not credited");
    }

    #[test]
    fn the_ring_wraps_and_a_clear_forgets() {
        let mut w = CreditWindow::new(0, 2, 1);
        for t in 0..8 {
            w.push(&x_of(t), &[act(t)]);
        }
        assert_eq!(w.len(), 3);
        assert_eq!(w.back(0).unwrap().0, &x_of(7));
        assert_eq!(w.back(2).unwrap().0, &x_of(5));
        assert!(w.back(3).is_none());
        w.clear();
        assert!(w.is_empty() && w.back(0).is_none());
        let mut actors = vec![Actor::new(20, 0.0)];
        w.credit(1.0, 1.0, 1.0, &mut actors, |_, _| 0.0);
        assert!(actors[0].w_mu().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn an_inconsistent_stored_window_is_refused() {
        let mut w = CreditWindow::new(1, 3, 1);
        w.push(&x_of(0), &[act(0)]);
        let text = serde_json::to_string(&w).unwrap();
        assert_eq!(serde_json::from_str::<CreditWindow>(&text).unwrap(), w);
        let bad = text.replace("\"max_ticks\":3", "\"max_ticks\":5");
        let e = serde_json::from_str::<CreditWindow>(&bad).unwrap_err();
        let says =
            "a credit window of 1..=5 ticks and a span of 1 for 1 joints cannot hold 4 states and 4 actions";
        assert!(e.to_string().contains(says), "{e}");
    }

    #[test]
    fn a_press_about_a_span_of_motion_credits_every_action_of_the_span() {
        // Delays of 2 to 3 ticks, a span of 2 actions: a press at tick 10 was judged at tick 8
        // or 7, having seen the motion of ticks 6-7 or 5-6. Backs 2..=4 (ticks 7, 6, 5) get
        // 1, 2 and 1 of the 4 (delay, action) pairs.
        let mut w = CreditWindow::with_span(2, 3, 2, 1);
        for t in 0..10 {
            w.push(&x_of(t), &[act(t)]);
        }
        let weights: Vec<(f64, ActiveFeatures)> = w.credited().map(|(c, x, _)| (c, *x)).collect();
        assert_eq!(weights, [(0.25, x_of(7)), (0.5, x_of(6)), (0.25, x_of(5))]);
        let mut actors = vec![Actor::new(40, 0.0)];
        w.credit(2.0, 1.0, 1.0, &mut actors, |x, _| if *x == x_of(6) { 1.0 } else { 0.0 });
        let w_mu = actors[0].w_mu();
        assert_eq!(w_mu[14], 0.25 * 2.0 * (act(7).a - act(7).mu), "tick 7: a quarter of the press");
        assert_eq!(w_mu[12], 0.5 * (2.0 - 1.0) * (act(6).a - act(6).mu), "tick 6: half, less its baseline");
        assert!(w_mu[..10].iter().all(|&v| v == 0.0) && w_mu[16..].iter().all(|&v| v == 0.0));
        // The weights of a full window add up to the press, whatever the span.
        for span in [1, 3, 17] {
            let mut w = CreditWindow::with_span(7, 26, span, 1);
            for t in 0..60 {
                w.push(&x_of(t), &[act(t)]);
            }
            let total: f64 = w.credited().map(|(c, _, _)| c).sum();
            assert!((total - 1.0).abs() < 1e-12, "span {span}: {total}");
        }
    }
}
