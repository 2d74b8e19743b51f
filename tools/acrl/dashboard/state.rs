//! What the dashboard knows about the running loop, built from the samples it reads: the last
//! seconds of the target and actual angle, the policy and the reward, what `H` (the learner's
//! model of the person's presses) predicts and whether it asks for feedback, the tick rate, a
//! sense-to-act figure, the reward source and the presses. Pure: samples and the time come in
//! as arguments; nothing allocates per sample once the state is built.

use acrl_feedback::Ask;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use acrl_shared::messages::{ALL_JOINTS, Action, JointState, MAX_JOINTS, Reward, RoleStatus};
use acrl_shared::services::Role;

/// How much of the run the charts show, in simulated seconds (tick / rate): at the paper's
/// 33 Hz the last 10 s of the person's time, a little under one reach-and-retract.
pub const WINDOW_S: f64 = 10.0;
/// The most points a chart keeps, whatever the rate (a terminal is a few hundred cells wide).
const MAX_POINTS: usize = 10_000;
/// How many of the latest actions the sense-to-act percentile is taken over.
pub const LATENCY_SAMPLES: usize = 1000;
/// The tick rate is counted in bins of this many ns ...
const RATE_BIN_NS: u64 = 50_000_000;
/// ... over this many complete bins: the last second.
const RATE_BINS: usize = 20;
/// The percentile of the sense-to-act figure.
const LATENCY_QUANTILE: f64 = 0.99;

/// The last `capacity` items pushed, always contiguous in memory (so a chart can borrow them
/// as one slice), in storage of twice that size allocated once: when it is full, the newer
/// half moves to the front, one copy every `capacity` pushes.
#[derive(Debug, Clone)]
pub struct Window<T> {
    buf: Vec<T>,
    capacity: usize,
}

impl<T: Copy> Window<T> {
    /// An empty window of the last `capacity` (at least 1) items.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self { buf: Vec::with_capacity(2 * capacity), capacity }
    }

    /// Adds `item`, forgetting the oldest once `capacity` are held.
    pub fn push(&mut self, item: T) {
        if self.buf.len() == 2 * self.capacity {
            self.buf.copy_within(self.capacity.., 0);
            self.buf.truncate(self.capacity);
        }
        self.buf.push(item);
    }

    /// The items held, oldest first.
    pub fn as_slice(&self) -> &[T] {
        &self.buf[self.buf.len().saturating_sub(self.capacity)..]
    }

    /// The newest item.
    pub fn last(&self) -> Option<&T> {
        self.buf.last()
    }

    /// How many items it holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

/// Counts ticks by their sensing time in [`RATE_BIN_NS`] bins and gives the count over the
/// last complete second; fixed storage.
#[derive(Debug, Clone)]
struct RateMeter {
    /// (bin number, ticks sensed in it), indexed by bin number modulo the length.
    bins: [(u64, u32); RATE_BINS + 1],
}

impl RateMeter {
    const EMPTY: u64 = u64::MAX;

    fn new() -> Self {
        Self { bins: [(Self::EMPTY, 0); RATE_BINS + 1] }
    }

    /// Counts `ticks` ticks sensed by `t_ns`.
    fn add(&mut self, t_ns: u64, ticks: u32) {
        let bin = t_ns / RATE_BIN_NS;
        let slot = &mut self.bins[(bin % self.bins.len() as u64) as usize];
        if slot.0 != bin {
            *slot = (bin, 0);
        }
        slot.1 = slot.1.saturating_add(ticks);
    }

    /// Ticks per second over the [`RATE_BINS`] complete bins before the one `now_ns` is in
    /// (the current bin is still filling).
    fn per_second(&self, now_ns: u64) -> f64 {
        let current = now_ns / RATE_BIN_NS;
        let first = current.saturating_sub(RATE_BINS as u64);
        let ticks: u64 = self
            .bins
            .iter()
            .filter(|(bin, _)| *bin != Self::EMPTY && (first..current).contains(bin))
            .map(|(_, n)| u64::from(*n))
            .sum();
        ticks as f64 * 1e9 / (RATE_BINS as u64 * RATE_BIN_NS) as f64
    }
}

/// A point of a chart: (simulated s, value).
pub type Point = (f64, f64);

/// The reward of the latest tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardFigures {
    /// What the learner received.
    pub total: f64,
    /// The environment's part.
    pub env: f64,
    /// The human part (the decayed trace).
    pub human: f64,
    /// The reward source, or its unknown code.
    pub source: Result<RewardSource, u32>,
    /// The generation of the reward process.
    pub generation: u32,
}

/// What `H` says of the latest action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFigures {
    /// `H(s, a)`: the press it expects for the action.
    pub h: f64,
    /// Whether it is sure of the action's state (`learner.model_known`).
    pub sure: bool,
}

/// The figures of the numbers panel; `None` until the first sample of its kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Numbers {
    /// The latest tick.
    pub tick: Option<u64>,
    /// The ticks of the run.
    pub steps: u64,
    /// Ticks sensed per second over the last second.
    pub rate: f64,
    /// The latest reward.
    pub reward: Option<RewardFigures>,
    /// The latest policy mean, rad.
    pub mu: Option<f64>,
    /// The latest policy standard deviation, rad.
    pub sigma: Option<f64>,
    /// The arm's deadline misses so far.
    pub misses: u32,
    /// The p99 of sensing to the learner's publishing of the action over the latest
    /// [`LATENCY_SAMPLES`] actions, ns: a lower bound of sense-to-act, which also counts the
    /// hop to the arm (only the arm sees the whole; it reports it at the end of the run).
    pub act_p99_ns: Option<u64>,
    /// Positive presses given here.
    pub presses_positive: u64,
    /// Negative presses given here.
    pub presses_negative: u64,
    /// Presses the rewards carried, from every feedback source.
    pub rewarded_presses: u64,
    /// What `H` says of the latest action, where the learner learns it.
    pub model: Option<ModelFigures>,
    /// Feedback is asked for now (`feedback.ask = "uncertain"` and `H` unsure here).
    pub asking: bool,
    /// Ticks on which feedback was asked for, and presses given here while it was.
    pub asked_ticks: u64,
    pub presses_asked: u64,
    /// The latest announced state of the arm ([`RoleStatus::READY`], ...).
    pub arm_state: Option<u32>,
    /// The arm has sent the joint state that ends the run.
    pub ended: bool,
    /// Each joint's error, with several joints.
    pub joints: Vec<JointFigures>,
}

/// The latest announcement of a role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RoleSeen {
    state: u32,
    tick: u64,
}

/// The dashboard's view of the loop.
#[derive(Debug, Clone)]
pub struct DashboardState {
    run: String,
    mode: &'static str,
    rate_hz: f64,
    steps: u64,
    threshold: f64,
    /// Each joint's name and range (the angle chart's y axis).
    names: Vec<String>,
    ranges: Vec<[f64; 2]>,
    /// Each joint's charts.
    charts: Vec<JointCharts>,
    /// The joint the keyboard's presses go to, `None` for every joint; the charts show it
    /// (the first joint for every joint).
    selected: Option<usize>,
    reward: Window<Point>,
    latency: Window<u64>,
    /// Where the percentile is selected, so that the latency window keeps its order.
    scratch: Vec<u64>,
    rate: RateMeter,
    last_joint: Option<JointState>,
    last_action: Option<Action>,
    last_reward: Option<Reward>,
    roles: [Option<RoleSeen>; Role::EVERY.len()],
    ticks_seen: u64,
    misses: u32,
    ended: bool,
    presses_positive: u64,
    presses_negative: u64,
    rewarded_presses: u64,
    last_press: Option<(f64, Option<u64>)>,
    ticks_per_s: f64,
    act_p99_ns: Option<u64>,
    /// Whether the learner learns `H`, whether feedback is asked only where it is unsure, and
    /// the credit of presses it is sure at.
    model: bool,
    ask: bool,
    model_known: f64,
    asking: bool,
    asked_ticks: u64,
    presses_asked: u64,
}

/// One joint's charts over the window.
#[derive(Debug, Clone)]
struct JointCharts {
    target: Window<Point>,
    theta: Window<Point>,
    band_high: Window<Point>,
    band_low: Window<Point>,
    mu: Window<Point>,
    sigma: Window<Point>,
    /// `H(s, a)` of each action, where the learner learns `H`.
    h: Window<Point>,
}

impl JointCharts {
    fn new(points: usize) -> Self {
        let window = || Window::new(points);
        Self {
            target: window(),
            theta: window(),
            band_high: window(),
            band_low: window(),
            mu: window(),
            sigma: window(),
            h: window(),
        }
    }
}

/// One joint's row of the numbers panel.
#[derive(Debug, Clone, PartialEq)]
pub struct JointFigures {
    pub name: String,
    /// `|theta - target|` at the latest tick, rad.
    pub error: f64,
    /// Whether the keyboard's presses go to this joint (every joint when all are).
    pub selected: bool,
}

impl DashboardState {
    /// An empty view of run `run` with configuration `cfg`.
    pub fn new(cfg: &Config, run: &str) -> Self {
        let points = ((WINDOW_S * cfg.run.rate_hz).ceil() as usize + 1).clamp(2, MAX_POINTS);
        let window = || Window::new(points);
        Self {
            run: run.to_string(),
            mode: cfg.run.mode.name(),
            rate_hz: cfg.run.rate_hz,
            steps: cfg.run.steps,
            threshold: cfg.reward.threshold,
            names: cfg.joints().iter().map(|j| j.name.clone()).collect(),
            ranges: cfg.joints().iter().map(|j| [j.arm.theta_min, j.arm.theta_max]).collect(),
            charts: vec![JointCharts::new(points); cfg.joint_count()],
            selected: None,
            reward: window(),
            latency: Window::new(LATENCY_SAMPLES),
            scratch: Vec::with_capacity(LATENCY_SAMPLES),
            rate: RateMeter::new(),
            last_joint: None,
            last_action: None,
            last_reward: None,
            roles: [None; Role::EVERY.len()],
            ticks_seen: 0,
            misses: 0,
            ended: false,
            presses_positive: 0,
            presses_negative: 0,
            rewarded_presses: 0,
            last_press: None,
            ticks_per_s: 0.0,
            act_p99_ns: None,
            model: cfg.learner.learns_model(),
            ask: cfg.feedback.ask == Ask::Uncertain,
            model_known: cfg.learner.model_known,
            asking: false,
            asked_ticks: 0,
            presses_asked: 0,
        }
    }

    /// The simulated time of tick `k`, s: the charts' x axis.
    fn time(&self, k: u64) -> f64 {
        k as f64 / self.rate_hz
    }

    /// Takes in a joint state; warm-up samples and ticks already seen are skipped.
    pub fn on_joint_state(&mut self, js: &JointState) {
        if js.header.is_warmup() {
            return;
        }
        self.misses = js.misses;
        if js.header.is_end() {
            self.ended = true;
            return;
        }
        if self.last_joint.is_some_and(|last| js.header.seq <= last.header.seq) {
            return;
        }
        let t = self.time(js.header.seq);
        for (j, c) in self.charts.iter_mut().enumerate().take(js.joints as usize) {
            c.target.push((t, js.target[j]));
            c.theta.push((t, js.theta[j]));
            c.band_high.push((t, js.target[j] + self.threshold));
            c.band_low.push((t, js.target[j] - self.threshold));
        }
        // The ticks since the last one seen: a watcher's lossy copy may skip some (lockstep
        // outruns its frames), and they were sensed all the same.
        let ticks = self.last_joint.map_or(1, |last| js.header.seq - last.header.seq);
        self.rate.add(js.header.t_origin_ns, u32::try_from(ticks).unwrap_or(u32::MAX));
        self.ticks_seen += 1;
        self.last_joint = Some(*js);
    }

    /// Takes in an action; warm-up samples and ticks already seen are skipped.
    pub fn on_action(&mut self, a: &Action) {
        if a.header.is_warmup() || self.last_action.is_some_and(|last| a.header.seq <= last.header.seq) {
            return;
        }
        let t = self.time(a.header.seq);
        for (j, c) in self.charts.iter_mut().enumerate().take(a.joints as usize) {
            c.mu.push((t, a.mu[j]));
            c.sigma.push((t, a.sigma[j]));
            if self.model {
                c.h.push((t, a.h[j]));
            }
        }
        // The action's origin is its tick's sensing time: sensing to the learner's send.
        self.latency.push(a.header.t_pub_ns.saturating_sub(a.header.t_origin_ns));
        if self.model {
            // Feedback is wanted where `H` is unsure of the joint the presses go to (of any
            // joint, when they go to every joint).
            let n = (a.joints as usize).clamp(1, MAX_JOINTS);
            let known = match self.selected {
                Some(j) => a.h_known[j],
                None => a.h_known[..n].iter().copied().fold(f64::INFINITY, f64::min),
            };
            self.asking = self.ask && known < self.model_known;
            self.asked_ticks += u64::from(self.asking);
        }
        self.last_action = Some(*a);
    }

    /// Takes in a reward; warm-up samples and ticks already rewarded (by an older
    /// generation during a swap) are skipped.
    pub fn on_reward(&mut self, r: &Reward) {
        if r.header.is_warmup() || self.last_reward.is_some_and(|last| r.header.seq <= last.header.seq) {
            return;
        }
        self.reward.push((self.time(r.header.seq), r.total[self.shown()]));
        self.rewarded_presses += u64::from(r.presses);
        self.last_reward = Some(*r);
    }

    /// Takes in a role's announcement.
    pub fn on_status(&mut self, s: &RoleStatus) {
        if let Some(slot) = self.roles.get_mut(s.role as usize) {
            *slot = Some(RoleSeen { state: s.state, tick: s.tick });
        }
    }

    /// The joint the charts show: the selected one, or the first.
    pub fn shown(&self) -> usize {
        self.selected.unwrap_or(0)
    }

    /// Selects the next joint for the presses and the charts: every joint, then each in
    /// turn, then every joint again (one joint: always every joint, which is that joint).
    /// The charts of a joint just selected hold the whole window already.
    pub fn select_next_joint(&mut self) {
        let n = self.names.len();
        self.selected = match self.selected {
            _ if n <= 1 => None,
            None => Some(0),
            Some(j) if j + 1 < n => Some(j + 1),
            Some(_) => None,
        };
        // The reward chart is of the joint shown: it starts again.
        self.reward = Window::new(self.reward.capacity());
    }

    /// The joint a press goes to, as [`HumanFeedback::joint`] says it.
    pub fn press_joint(&self) -> u32 {
        self.selected.map_or(ALL_JOINTS, |j| j as u32)
    }

    /// Counts a press of value `value` given here, at the latest tick seen.
    pub fn on_press(&mut self, value: f64) {
        if value > 0.0 {
            self.presses_positive += 1;
        } else {
            self.presses_negative += 1;
        }
        self.last_press = Some((value, self.last_joint.map(|js| js.header.seq)));
        self.presses_asked += u64::from(self.asking);
    }

    /// Updates the figures taken over a span of time, for a frame drawn at `now_ns`.
    pub fn refresh(&mut self, now_ns: u64) {
        self.ticks_per_s = self.rate.per_second(now_ns);
        let recent = self.latency.as_slice();
        self.act_p99_ns = if recent.is_empty() {
            None
        } else {
            self.scratch.clear();
            self.scratch.extend_from_slice(recent);
            // Nearest rank: the smallest value at or above 99 % of the samples.
            let rank = ((LATENCY_QUANTILE * self.scratch.len() as f64).ceil() as usize).max(1) - 1;
            Some(*self.scratch.select_nth_unstable(rank).1)
        };
    }

    /// The figures of the numbers panel (the time-based ones as of the last
    /// [`DashboardState::refresh`]).
    pub fn numbers(&self) -> Numbers {
        Numbers {
            tick: self.last_joint.map(|js| js.header.seq),
            steps: self.steps,
            rate: self.ticks_per_s,
            reward: self.last_reward.map(|r| RewardFigures {
                total: r.total[self.shown()],
                env: r.env[self.shown()],
                human: r.human[self.shown()],
                source: u8::try_from(r.source).ok().and_then(RewardSource::from_code).ok_or(r.source),
                generation: r.generation,
            }),
            mu: self.last_action.map(|a| a.mu[self.shown()]),
            sigma: self.last_action.map(|a| a.sigma[self.shown()]),
            misses: self.misses,
            act_p99_ns: self.act_p99_ns,
            presses_positive: self.presses_positive,
            presses_negative: self.presses_negative,
            rewarded_presses: self.rewarded_presses,
            model: self
                .last_action
                .filter(|_| self.model)
                .map(|a| (a.h[self.shown()], a.h_known[self.shown()]))
                .map(|(h, known)| ModelFigures { h, sure: known >= self.model_known }),
            asking: self.asking,
            asked_ticks: self.asked_ticks,
            presses_asked: self.presses_asked,
            arm_state: self.roles[Role::Arm.code() as usize].map(|r| r.state),
            ended: self.ended,
            joints: self.joint_figures(),
        }
    }

    /// The run's name.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// The clock mode's name.
    pub fn mode(&self) -> &'static str {
        self.mode
    }

    /// The control rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The on-target threshold, rad.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Every joint's row of the numbers panel (none with one joint: the panel is its).
    fn joint_figures(&self) -> Vec<JointFigures> {
        let Some(js) = self.last_joint.filter(|_| self.names.len() > 1) else { return Vec::new() };
        (self.names.iter().enumerate())
            .map(|(j, name)| JointFigures {
                name: name.clone(),
                error: (js.theta[j] - js.target[j]).abs(),
                selected: self.selected.is_none_or(|s| s == j),
            })
            .collect()
    }

    /// The name of the joint the charts show.
    pub fn shown_name(&self) -> &str {
        &self.names[self.shown()]
    }

    /// How many joints the run has.
    pub fn joint_count(&self) -> usize {
        self.names.len()
    }

    /// The shown joint's range, rad: the angle chart's y axis.
    pub fn theta_range(&self) -> [f64; 2] {
        self.ranges[self.shown()]
    }

    fn charts(&self) -> &JointCharts {
        &self.charts[self.shown()]
    }

    /// The shown joint's target angle over the window, as (simulated s, rad).
    pub fn target(&self) -> &[Point] {
        self.charts().target.as_slice()
    }

    /// The shown joint's actual angle over the window.
    pub fn theta(&self) -> &[Point] {
        self.charts().theta.as_slice()
    }

    /// The upper and lower edge of the threshold band around the shown joint's target.
    pub fn band(&self) -> (&[Point], &[Point]) {
        (self.charts().band_high.as_slice(), self.charts().band_low.as_slice())
    }

    /// The shown joint's policy mean over the window, rad.
    pub fn mu(&self) -> &[Point] {
        self.charts().mu.as_slice()
    }

    /// The shown joint's policy standard deviation over the window, rad.
    pub fn sigma(&self) -> &[Point] {
        self.charts().sigma.as_slice()
    }

    /// The reward over the window.
    pub fn reward(&self) -> &[Point] {
        self.reward.as_slice()
    }

    /// What `H` predicted of each of the shown joint's actions over the window (empty
    /// without `H`).
    pub fn h(&self) -> &[Point] {
        self.charts().h.as_slice()
    }

    /// Whether feedback is asked only where `H` is unsure.
    pub fn asks(&self) -> bool {
        self.ask
    }

    /// The charts' x range, simulated s: the window ending at the latest tick, or starting at
    /// 0 while the run is younger than the window.
    pub fn x_bounds(&self) -> [f64; 2] {
        let newest = self.charts().target.last().map_or(0.0, |p| p.0);
        let low = (newest - WINDOW_S).max(0.0);
        [low, low + WINDOW_S]
    }

    /// The latest press given here: its value and the tick the dashboard had last seen.
    pub fn last_press(&self) -> Option<(f64, Option<u64>)> {
        self.last_press
    }

    /// The latest reward taken in (warm-up samples and repeats skipped).
    pub fn last_reward(&self) -> Option<&Reward> {
        self.last_reward.as_ref()
    }

    /// How many ticks the dashboard has seen.
    pub fn ticks_seen(&self) -> u64 {
        self.ticks_seen
    }

    /// The latest tick each role announced, with its state, by role.
    pub fn roles(&self) -> impl Iterator<Item = (Role, u32, u64)> + '_ {
        Role::ALL
            .into_iter()
            .filter_map(|role| self.roles[role.code() as usize].map(|seen| (role, seen.state, seen.tick)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_shared::messages::{Header, slots};

    const MS: u64 = 1_000_000;

    fn joint(k: u64, t_ns: u64, theta: f64, target: f64) -> JointState {
        let (theta, target) = (slots(&[theta]), slots(&[target]));
        JointState { header: Header::new(k, t_ns, t_ns), theta, target, joints: 1, ..Default::default() }
    }

    #[test]
    fn with_two_joints_tab_moves_the_charts_and_the_presses_from_every_joint_to_each() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/two_joints.toml");
        let cfg = Config::load(Some(&file), &[]).unwrap();
        let mut s = DashboardState::new(&cfg, "t");
        for k in 0..10 {
            let (theta, target) = (slots(&[0.5, 0.1]), slots(&[0.6, -0.2]));
            let header = Header::new(k, k * 30 * MS, k * 30 * MS);
            s.on_joint_state(&JointState { header, theta, target, joints: 2, ..Default::default() });
            let (mu, sigma) = (slots(&[0.01, -0.02]), slots(&[1.0, 2.0]));
            s.on_action(&Action { header, mu, sigma, joints: 2, ..Default::default() });
        }
        // Every joint at first: the charts show the first, a press goes to all.
        assert_eq!((s.shown(), s.press_joint()), (0, ALL_JOINTS));
        assert_eq!(s.theta().last().unwrap().1, 0.5);
        let rows = s.numbers().joints;
        assert_eq!(rows.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["elbow", "wrist"]);
        assert!(rows.iter().all(|j| j.selected));
        assert!((rows[1].error - 0.3).abs() < 1e-12);
        s.select_next_joint();
        assert_eq!((s.shown(), s.press_joint()), (0, 0));
        s.select_next_joint();
        // The wrist's charts hold the ticks seen while the elbow was shown.
        assert_eq!((s.shown(), s.press_joint(), s.shown_name()), (1, 1, "wrist"));
        assert_eq!(s.theta().len(), 10);
        assert_eq!(s.theta().last().unwrap().1, 0.1);
        assert_eq!(s.sigma().last().unwrap().1, 2.0);
        assert_eq!(s.numbers().mu, Some(-0.02));
        assert_eq!(s.numbers().joints.iter().map(|j| j.selected).collect::<Vec<_>>(), [false, true]);
        s.select_next_joint();
        assert_eq!(s.press_joint(), ALL_JOINTS, "and back to every joint");
        // One joint: Tab changes nothing.
        let mut one = DashboardState::new(&Config::paper(), "t");
        one.select_next_joint();
        assert_eq!((one.press_joint(), one.numbers().joints.len()), (ALL_JOINTS, 0));
    }

    #[test]
    fn a_window_keeps_the_last_items_contiguous_without_growing() {
        let mut w = Window::new(3);
        assert!(w.as_slice().is_empty());
        for i in 0..3 {
            w.push(i);
        }
        assert_eq!(w.as_slice(), [0, 1, 2]);
        let storage = w.buf.capacity();
        for i in 3..1000 {
            w.push(i);
            assert_eq!(w.as_slice(), [i - 2, i - 1, i]);
        }
        assert_eq!(w.buf.capacity(), storage, "no allocation once warmed up");
        assert_eq!(w.last(), Some(&999));
    }

    #[test]
    fn the_charts_hold_the_last_ten_seconds_of_ticks() {
        let cfg = Config::paper();
        let mut s = DashboardState::new(&cfg, "t");
        let per_window = (WINDOW_S * cfg.run.rate_hz).ceil() as usize + 1;
        for k in 0..5000 {
            s.on_joint_state(&joint(k, k * 30 * MS, 0.5, 0.6));
        }
        assert_eq!(s.target().len(), per_window);
        assert_eq!(s.theta().len(), per_window);
        assert_eq!(s.target().last().unwrap().0, 4999.0 / cfg.run.rate_hz);
        let [lo, hi] = s.x_bounds();
        assert!((hi - 4999.0 / cfg.run.rate_hz).abs() < 1e-9 && (hi - lo - WINDOW_S).abs() < 1e-9);
        let (high, low) = s.band();
        assert!((high[0].1 - 0.7).abs() < 1e-12 && (low[0].1 - 0.5).abs() < 1e-12);
        // A very fast run keeps at most MAX_POINTS.
        let mut fast = cfg.clone();
        fast.run.rate_hz = 1e6;
        assert_eq!(DashboardState::new(&fast, "t").charts[0].target.capacity(), MAX_POINTS);
    }

    #[test]
    fn warm_up_repeats_and_the_end_are_not_plotted() {
        let mut s = DashboardState::new(&Config::paper(), "t");
        let mut warm = joint(0, 0, 9.0, 9.0);
        warm.header = warm.header.with_flags(Header::WARMUP);
        s.on_joint_state(&warm);
        s.on_joint_state(&joint(0, 0, 0.5, 0.5));
        s.on_joint_state(&joint(1, 30 * MS, 0.6, 0.5));
        s.on_joint_state(&joint(1, 30 * MS, 0.7, 0.5));
        let mut end = joint(2, 60 * MS, 0.0, 0.0);
        end.header = end.header.with_flags(Header::END);
        end.misses = 4;
        s.on_joint_state(&end);
        assert_eq!(s.theta().iter().map(|p| p.1).collect::<Vec<_>>(), [0.5, 0.6]);
        assert_eq!(s.ticks_seen(), 2);
        let n = s.numbers();
        assert!(n.ended);
        assert_eq!((n.tick, n.misses), (Some(1), 4));
    }

    #[test]
    fn the_rate_counts_the_ticks_sensed_in_the_last_second() {
        let mut s = DashboardState::new(&Config::paper(), "t");
        // 33 Hz for 3 s, then silence.
        let period = 1_000_000_000 / 33;
        for k in 0..99 {
            s.on_joint_state(&joint(k, 1_000_000_000 + k * period, 0.5, 0.5));
        }
        s.refresh(4_000_000_000);
        assert!((s.numbers().rate - 33.0).abs() <= 1.0, "{}", s.numbers().rate);
        s.refresh(6_000_000_000);
        assert_eq!(s.numbers().rate, 0.0);
        // Seeing every third tick of 99 a second (a watcher's lossy copy) is still 99.
        for k in (99..99 + 3 * 99).step_by(3) {
            s.on_joint_state(&joint(k, 7_000_000_000 + (k - 99) * period / 3, 0.5, 0.5));
        }
        s.refresh(10_000_000_000);
        assert!((s.numbers().rate - 99.0).abs() <= 3.0, "{}", s.numbers().rate);
    }

    #[test]
    fn the_latency_figure_is_the_p99_of_the_latest_actions() {
        let mut s = DashboardState::new(&Config::paper(), "t");
        assert_eq!(s.numbers().act_p99_ns, None);
        // 1..=2000 us: the latest 1000 are 1001..=2000 us, whose p99 is 1990 us.
        for k in 0..2000u64 {
            let t0 = k * 30 * MS;
            let header = Header::new(k, t0, t0 + (k + 1) * 1000);
            s.on_action(&Action {
                header,
                mu: slots(&[0.01]),
                sigma: slots(&[0.2]),
                joints: 1,
                ..Default::default()
            });
        }
        s.refresh(0);
        assert_eq!(s.numbers().act_p99_ns, Some(1_990_000));
        assert_eq!(s.latency.as_slice()[0], 1_001_000, "the window keeps its order");
        assert_eq!((s.numbers().mu, s.numbers().sigma), (Some(0.01), Some(0.2)));
    }

    #[test]
    fn rewards_name_their_source_and_count_the_presses_they_carry() {
        let mut s = DashboardState::new(&Config::paper(), "t");
        let reward = |k, presses, source| Reward {
            header: Header::new(k, 0, 0),
            total: slots(&[0.5]),
            env: slots(&[-0.5]),
            human: slots(&[1.0]),
            presses,
            source,
            generation: 2,
            joints: 1,
        };
        s.on_reward(&reward(0, 1, u32::from(RewardSource::FixedPlusHuman.code())));
        s.on_reward(&reward(0, 1, u32::from(RewardSource::FixedPlusHuman.code())));
        s.on_reward(&reward(1, 2, u32::from(RewardSource::FixedPlusHuman.code())));
        let r = s.numbers().reward.unwrap();
        assert_eq!(r.source, Ok(RewardSource::FixedPlusHuman));
        assert_eq!((r.total, r.env, r.human, r.generation), (0.5, -0.5, 1.0, 2));
        assert_eq!(s.numbers().rewarded_presses, 3);
        assert_eq!(s.last_reward().map(|r| r.header.seq), Some(1), "the repeat of tick 0 was skipped");
        s.on_reward(&reward(2, 0, 77));
        assert_eq!(s.numbers().reward.unwrap().source, Err(77));
    }

    #[test]
    fn presses_and_role_states_are_counted() {
        let mut s = DashboardState::new(&Config::paper(), "t");
        s.on_joint_state(&joint(7, 0, 0.5, 0.5));
        s.on_press(1.0);
        s.on_press(1.0);
        s.on_press(-0.5);
        let n = s.numbers();
        assert_eq!((n.presses_positive, n.presses_negative), (2, 1));
        assert_eq!(s.last_press(), Some((-0.5, Some(7))));
        assert_eq!(n.arm_state, None);
        let status =
            RoleStatus { role: Role::Arm.code(), state: RoleStatus::RUNNING, tick: 7, ..Default::default() };
        s.on_status(&status);
        s.on_status(&RoleStatus { role: 999, ..Default::default() });
        assert_eq!(s.numbers().arm_state, Some(RoleStatus::RUNNING));
        assert_eq!(s.roles().collect::<Vec<_>>(), [(Role::Arm, RoleStatus::RUNNING, 7)]);
    }
}
