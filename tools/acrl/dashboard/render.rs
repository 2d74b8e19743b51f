//! Draws the dashboard: a heading with the run, a chart of the target and actual angle with
//! the threshold band, charts of the policy and of the reward (with what `H`, the learner's
//! model of the presses, predicts), the numbers panel, and the line of key bindings. The same view serves the person giving keyboard feedback and a watcher
//! (`acrl watch`); a [`Chrome`] says which. Reads the state only; any ratatui backend will do
//! (the tests use the headless `TestBackend`).

use super::keys::KeyBindings;
use super::state::{DashboardState, Numbers, WINDOW_S};
use acrl_shared::messages::{ALL_JOINTS, RoleStatus};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph};

/// Title of the angle chart.
pub const ANGLE_TITLE: &str = " Angle (rad): target, actual and the threshold band ";
/// Title of the policy chart.
pub const POLICY_TITLE: &str = " Policy (rad): mu, sigma ";
/// Title of the reward chart.
pub const REWARD_TITLE: &str = " Reward ";
/// The label of what `H` predicts, in the numbers panel and the reward chart's legend.
pub const MODEL_LABEL: &str = "Ĥ predicts";
/// The label of the prompt for feedback.
pub const ASK_LABEL: &str = "feedback";
/// Title of the numbers panel.
pub const NUMBERS_TITLE: &str = " Numbers ";
/// Width of the numbers panel, borders included.
const NUMBERS_WIDTH: u16 = 36;
/// Width of the labels in the numbers panel.
const LABEL_WIDTH: usize = 15;
/// Room above and below the data of an auto-scaled chart, as a share of its span.
const MARGIN: f64 = 0.1;

const TARGET: Color = Color::Yellow;
const ACTUAL: Color = Color::Cyan;
const BAND: Color = Color::DarkGray;
const MU: Color = Color::Green;
const SIGMA: Color = Color::Magenta;
const REWARD: Color = Color::LightBlue;
const MODEL: Color = Color::LightRed;

/// Who the dashboard is drawn for: what its heading calls it, the line of keys, and whether
/// presses are given from it (then it counts them).
#[derive(Debug, Clone, PartialEq)]
pub struct Chrome {
    title: &'static str,
    keys: String,
    presses_here: bool,
}

impl Chrome {
    /// The keyboard feedback's dashboard, with its bindings.
    pub fn keyboard(bindings: &KeyBindings) -> Self {
        Self { title: "acrl keyboard feedback", keys: bindings.describe(), presses_here: true }
    }

    /// A read-only watcher's dashboard (`acrl watch`): it gives no presses.
    pub fn watch() -> Self {
        Self {
            title: "acrl watch",
            keys: "q, Esc or Ctrl-C: leave (the run goes on; this view only reads)".to_string(),
            presses_here: false,
        }
    }
}

/// Draws the whole dashboard into `frame`.
pub fn render(frame: &mut Frame, state: &DashboardState, chrome: &Chrome) {
    let [heading, body, keys] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)])
            .areas(frame.area());
    let [charts, numbers] =
        Layout::horizontal([Constraint::Min(0), Constraint::Length(NUMBERS_WIDTH)]).areas(body);
    let [angle, policy, reward] = Layout::vertical([
        Constraint::Percentage(50),
        Constraint::Percentage(25),
        Constraint::Percentage(25),
    ])
    .areas(charts);

    let n = state.numbers();
    frame.render_widget(Paragraph::new(heading_line(state, &n, chrome.title)), heading);
    render_angle(frame, angle, state);
    render_policy(frame, policy, state);
    render_reward(frame, reward, state);
    let row = |(label, value): (&str, String)| {
        // The prompt stands out while it asks.
        let style = if label == ASK_LABEL && n.asking {
            Style::new().fg(Color::Black).bg(Color::Yellow).add_modifier(Modifier::BOLD)
        } else {
            Style::new()
        };
        Line::from(vec![Span::raw(format!("{label:<LABEL_WIDTH$}")), Span::styled(value, style)])
    };
    let mut lines: Vec<Line> = number_rows(state, &n, chrome.presses_here).into_iter().map(row).collect();
    let processes = process_rows(state);
    if !processes.is_empty() {
        lines.push(Line::default());
        lines.push(Line::styled("processes", Style::new().add_modifier(Modifier::BOLD)));
        lines.extend(processes.into_iter().map(row));
    }
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(NUMBERS_TITLE)), numbers);
    let keys_line = if state.joint_count() > 1 {
        format!(
            "{}   Tab: {}",
            chrome.keys,
            if chrome.presses_here { "next joint" } else { "show the next joint" }
        )
    } else {
        chrome.keys.clone()
    };
    frame.render_widget(Paragraph::new(keys_line).style(Style::new().fg(Color::Gray)), keys);
}

/// The heading: what is running and where it is.
fn heading_line(state: &DashboardState, n: &Numbers, title: &'static str) -> Line<'static> {
    let phase = if n.ended {
        "the run has ended".to_string()
    } else if n.tick.is_none() {
        "waiting for the first tick".to_string()
    } else {
        match n.arm_state {
            Some(RoleStatus::FINISHED) => "the arm has finished".to_string(),
            Some(RoleStatus::FAILED) => "the arm has failed".to_string(),
            _ => "running".to_string(),
        }
    };
    Line::from(vec![
        Span::styled(title, Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(format!(
            " · run {} · {} {} Hz · {}",
            state.run(),
            state.mode(),
            trim(state.rate_hz()),
            phase
        )),
    ])
}

/// The rows of the numbers panel, as (label, value); a dash until a figure is known. The
/// presses given here are counted only where they can be (`presses_here`); the presses the
/// rewards carried, from every source, always.
pub fn number_rows(state: &DashboardState, n: &Numbers, presses_here: bool) -> Vec<(&'static str, String)> {
    let dash = || "-".to_string();
    let mut rows = vec![
        ("step", n.tick.map_or_else(dash, |k| format!("{k} / {}", n.steps))),
        ("rate", format!("{:.1} ticks/s", n.rate)),
    ];
    match n.reward {
        Some(r) => {
            rows.push(("reward", format!("{:+.3}", r.total)));
            rows.push(("  env / human", format!("{:+.3} / {:+.3}", r.env, r.human)));
            let source = match r.source {
                Ok(s) => s.name().to_string(),
                Err(code) => format!("unknown ({code})"),
            };
            rows.push(("reward source", format!("{source} (gen {})", r.generation)));
        }
        None => {
            rows.push(("reward", dash()));
            rows.push(("  env / human", dash()));
            rows.push(("reward source", dash()));
        }
    }
    rows.push(("mu", n.mu.map_or_else(dash, |v| format!("{v:+.4} rad"))));
    rows.push(("sigma", n.sigma.map_or_else(dash, |v| format!("{v:.4} rad"))));
    if let Some(m) = n.model {
        // What the model thinks the person would press for what the arm does now.
        rows.push((MODEL_LABEL, format!("{:+.3} ({})", m.h, if m.sure { "sure" } else { "unsure" })));
    }
    if state.asks() {
        let ask = if n.asking { "wanted here" } else { "not needed here" };
        rows.push((ASK_LABEL, ask.to_string()));
    }
    // Every joint's error now; the marked one is the one the charts show and the presses go to
    // (every one, when presses go to every joint).
    for (i, j) in n.joints.iter().enumerate() {
        let mark = if j.selected { ">" } else { " " };
        rows.push((
            if i == 0 { "joints |error|" } else { "" },
            format!("{mark} {} {:.3} rad", j.name, j.error),
        ));
    }
    if n.joints.len() > 1 && presses_here {
        let to = if state.press_joint() == ALL_JOINTS {
            "every joint".to_string()
        } else {
            state.shown_name().to_string()
        };
        rows.push(("  presses to", to));
    }
    rows.push(("misses", n.misses.to_string()));
    // Only the arm sees the action arrive; this is sensing to the learner's send.
    rows.push(("sense-act p99", n.act_p99_ns.map_or_else(dash, |ns| format!(">= {}", duration(ns)))));
    if !presses_here {
        rows.push(("presses", format!("{} rewarded", n.rewarded_presses)));
        return rows;
    }
    rows.push(("presses", format!("+{}  -{}", n.presses_positive, n.presses_negative)));
    let last = match state.last_press() {
        Some((value, Some(k))) => format!("{value:+} at tick {k}"),
        Some((value, None)) => format!("{value:+} before tick 0"),
        None => dash(),
    };
    rows.push(("  last press", last));
    rows.push(("  rewarded", format!("{} (all sources)", n.rewarded_presses)));
    if state.asks() {
        let given = n.presses_positive + n.presses_negative;
        rows.push(("  when asked", format!("{} of {given}", n.presses_asked)));
    }
    rows
}

/// The processes' latest announcements, as (role, state at tick), for the rows below the
/// numbers.
pub fn process_rows(state: &DashboardState) -> Vec<(&'static str, String)> {
    state
        .roles()
        .map(|(role, st, tick)| {
            let name = match st {
                RoleStatus::READY => "ready",
                RoleStatus::RUNNING => "running",
                RoleStatus::FINISHED => "finished",
                RoleStatus::FAILED => "failed",
                _ => "unknown",
            };
            (role.name(), format!("{name} at tick {tick}"))
        })
        .collect()
}

/// A duration in ns as the latency table prints it: `123 us`, `1.23 ms`.
pub fn duration(ns: u64) -> String {
    let us = ns as f64 / 1e3;
    if us < 1000.0 { format!("{us:.0} us") } else { format!("{:.2} ms", us / 1e3) }
}

/// A rate without needless decimals: `33`, `33.3`.
fn trim(v: f64) -> String {
    if v.fract() == 0.0 { format!("{v:.0}") } else { format!("{v}") }
}

/// The x axis shared by the charts: simulated seconds over the window.
fn time_axis(state: &DashboardState) -> Axis<'static> {
    let [lo, hi] = state.x_bounds();
    Axis::default()
        .bounds([lo, hi])
        .labels([format!("{lo:.0} s"), format!("{:.0} s", lo + WINDOW_S / 2.0), format!("{hi:.0} s")])
        .style(Style::new().fg(Color::Gray))
}

/// A y axis over `[lo, hi]` labelled at both ends and the middle.
fn value_axis(lo: f64, hi: f64, decimals: usize) -> Axis<'static> {
    let mid = (lo + hi) / 2.0;
    Axis::default()
        .bounds([lo, hi])
        .labels([format!("{lo:.decimals$}"), format!("{mid:.decimals$}"), format!("{hi:.decimals$}")])
        .style(Style::new().fg(Color::Gray))
}

/// The range of the y values of `series`, widened by [`MARGIN`] (and to a unit span when
/// flat or empty, so the chart has an axis to draw).
fn y_range(series: &[&[(f64, f64)]]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .filter(|p| p.1.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span == 0.0 {
        return (lo - 0.5, hi + 0.5);
    }
    (lo - MARGIN * span, hi + MARGIN * span)
}

fn line<'a>(name: Option<&'a str>, data: &'a [(f64, f64)], color: Color) -> Dataset<'a> {
    let d = Dataset::default().data(data).marker(Marker::Braille).graph_type(GraphType::Line).style(color);
    match name {
        Some(n) => d.name(n),
        None => d,
    }
}

/// A chart's title, with the name of the joint it shows when the arm has several.
fn joint_title(state: &DashboardState, title: &'static str) -> String {
    if state.joint_count() > 1 { format!("{}· {} ", title, state.shown_name()) } else { title.to_string() }
}

fn render_angle(frame: &mut Frame, area: Rect, state: &DashboardState) {
    let (high, low) = state.band();
    let [lo, hi] = state.theta_range();
    let chart = Chart::new(vec![
        line(None, high, BAND),
        line(None, low, BAND),
        line(Some("target"), state.target(), TARGET),
        line(Some("actual"), state.theta(), ACTUAL),
    ])
    .block(Block::bordered().title(joint_title(state, ANGLE_TITLE)))
    .x_axis(time_axis(state))
    .y_axis(value_axis(lo, hi, 2));
    frame.render_widget(chart, area);
}

fn render_policy(frame: &mut Frame, area: Rect, state: &DashboardState) {
    let (lo, hi) = y_range(&[state.mu(), state.sigma()]);
    let chart = Chart::new(vec![line(Some("mu"), state.mu(), MU), line(Some("sigma"), state.sigma(), SIGMA)])
        .block(Block::bordered().title(joint_title(state, POLICY_TITLE)))
        .x_axis(time_axis(state))
        .y_axis(value_axis(lo, hi, 3));
    frame.render_widget(chart, area);
}

fn render_reward(frame: &mut Frame, area: Rect, state: &DashboardState) {
    let (lo, hi) = y_range(&[state.reward(), state.h()]);
    let mut lines = vec![line(None, state.reward(), REWARD)];
    if !state.h().is_empty() {
        lines[0] = line(Some("reward"), state.reward(), REWARD);
        lines.push(line(Some(MODEL_LABEL), state.h(), MODEL));
    }
    let chart = Chart::new(lines)
        .block(Block::bordered().title(joint_title(state, REWARD_TITLE)))
        .x_axis(time_axis(state))
        .y_axis(value_axis(lo, hi, 2));
    frame.render_widget(chart, area);
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_reward::RewardSource;
    use acrl_shared::Config;
    use acrl_shared::messages::{Action, Header, JointState, MAX_JOINTS, Reward, slots};
    use acrl_shared::services::Role;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    const PERIOD_NS: u64 = 1_000_000_000 / 33;

    /// A state of 400 ticks at 33 Hz with known latest values.
    fn known_state(cfg: &Config) -> DashboardState {
        let mut s = DashboardState::new(cfg, "demo");
        for k in 0..400u64 {
            let t = 1_000_000_000 + k * PERIOD_NS;
            let target = if (k / 100) % 2 == 0 { 0.5 } else { 1.1 };
            let js = JointState {
                header: Header::new(k, t, t),
                theta: slots(&[0.8]),
                target: slots(&[target]),
                misses: 2,
                joints: 1,
                ..Default::default()
            };
            s.on_joint_state(&js);
            let header = Header::new(k, t, t + 123_000);
            s.on_action(&Action {
                header,
                mu: slots(&[0.0123]),
                sigma: slots(&[0.0456]),
                joints: 1,
                ..Default::default()
            });
            s.on_reward(&Reward {
                header: Header::new(k, t, t),
                total: slots(&[0.75]),
                env: slots(&[-0.25]),
                human: slots(&[1.0]),
                presses: u32::from(k == 390),
                source: u32::from(RewardSource::FixedPlusHuman.code()),
                generation: 1,
                joints: 1,
            });
        }
        for v in [1.0, 1.0, 1.0, -0.5] {
            s.on_press(v);
        }
        let arm = RoleStatus { role: Role::Arm.code(), state: RoleStatus::RUNNING, ..Default::default() };
        s.on_status(&arm);
        s.refresh(1_000_000_000 + 400 * PERIOD_NS);
        s
    }

    /// The rendered screen as lines of text.
    fn draw(state: &DashboardState, chrome: &Chrome, width: u16, height: u16) -> Vec<String> {
        let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
        terminal.draw(|f| render(f, state, chrome)).unwrap();
        let buffer = terminal.backend().buffer();
        (0..height).map(|y| (0..width).map(|x| buffer[(x, y)].symbol()).collect::<String>()).collect()
    }

    fn row_with<'a>(screen: &'a [String], text: &str) -> &'a str {
        screen
            .iter()
            .find(|l| l.contains(text))
            .unwrap_or_else(|| panic!("no '{text}' in\n{}", screen.join("\n")))
    }

    /// The value beside `label` in the numbers panel.
    fn value<'a>(screen: &'a [String], label: &str) -> &'a str {
        let cell = format!("│{label:<LABEL_WIDTH$}");
        let row = row_with(screen, &cell);
        let start = row.find(&cell).expect("found") + cell.len();
        row[start..].trim_end_matches([' ', '│']).trim()
    }

    #[test]
    fn the_dashboard_shows_its_panels_and_numbers() {
        let cfg = Config::paper();
        let state = known_state(&cfg);
        let bindings = KeyBindings::new(&cfg.feedback).unwrap();
        let screen = draw(&state, &Chrome::keyboard(&bindings), 120, 40);
        let text = screen.join("\n");
        for title in [ANGLE_TITLE, POLICY_TITLE, REWARD_TITLE, NUMBERS_TITLE] {
            assert!(text.contains(title.trim()), "no panel '{title}' in\n{text}");
        }
        assert!(row_with(&screen, "acrl keyboard feedback").contains("run demo · lockstep 33 Hz · running"));
        assert_eq!(value(&screen, "step"), "399 / 40000");
        assert_eq!(value(&screen, "rate"), "33.0 ticks/s");
        assert_eq!(value(&screen, "reward"), "+0.750");
        assert_eq!(value(&screen, "  env / human"), "-0.250 / +1.000");
        assert_eq!(value(&screen, "reward source"), "fixed+human (gen 1)");
        assert_eq!(value(&screen, "mu"), "+0.0123 rad");
        assert_eq!(value(&screen, "sigma"), "0.0456 rad");
        assert_eq!(value(&screen, "misses"), "2");
        assert_eq!(value(&screen, "sense-act p99"), ">= 123 us");
        assert_eq!(value(&screen, "presses"), "+3  -1");
        assert_eq!(value(&screen, "  last press"), "-0.5 at tick 399");
        assert_eq!(value(&screen, "  rewarded"), "1 (all sources)");
        assert_eq!(value(&screen, "arm"), "running at tick 0");
        assert!(screen.last().unwrap().contains("+ or Up: good (+1)   - or Down: bad (-0.5)   q: leave"));
        // The chart's legend and its time axis: the last 10 s of the 400 ticks.
        assert!(text.contains("target") && text.contains("actual"), "{text}");
        assert!(text.contains("2 s") && text.contains("12 s"), "{text}");
        // Something is plotted in the angle chart.
        assert!(text.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)), "{text}");
    }

    #[test]
    fn an_empty_dashboard_waits_with_dashes() {
        let cfg = Config::paper();
        let state = DashboardState::new(&cfg, "demo");
        let bindings = KeyBindings::new(&cfg.feedback).unwrap();
        let screen = draw(&state, &Chrome::keyboard(&bindings), 100, 30);
        assert!(row_with(&screen, "acrl keyboard feedback").contains("waiting for the first tick"));
        assert_eq!(value(&screen, "step"), "-");
        assert_eq!(value(&screen, "sense-act p99"), "-");
        assert_eq!(value(&screen, "presses"), "+0  -0");
    }

    #[test]
    fn a_tiny_terminal_does_not_panic() {
        let cfg = Config::paper();
        let state = known_state(&cfg);
        let bindings = KeyBindings::new(&cfg.feedback).unwrap();
        for chrome in [Chrome::keyboard(&bindings), Chrome::watch()] {
            for (w, h) in [(1, 1), (10, 3), (40, 8), (200, 60)] {
                draw(&state, &chrome, w, h);
            }
        }
    }

    #[test]
    fn a_watcher_sees_the_same_figures_and_only_the_rewarded_presses() {
        let cfg = Config::paper();
        let state = known_state(&cfg);
        let screen = draw(&state, &Chrome::watch(), 120, 40);
        assert!(row_with(&screen, "acrl watch").contains("run demo · lockstep 33 Hz · running"));
        assert_eq!(value(&screen, "step"), "399 / 40000");
        assert_eq!(value(&screen, "mu"), "+0.0123 rad");
        assert_eq!(value(&screen, "reward"), "+0.750");
        assert_eq!(value(&screen, "arm"), "running at tick 0");
        assert_eq!(value(&screen, "presses"), "1 rewarded");
        let text = screen.join("\n");
        assert!(!text.contains("last press") && !text.contains("good (+1)"), "{text}");
        assert!(screen.last().unwrap().starts_with("q, Esc or Ctrl-C: leave (the run goes on"));
    }

    #[test]
    fn the_dashboard_shows_what_h_predicts_and_asks_only_where_it_is_unsure() {
        let sets = ["learner.model=true".to_string(), "feedback.ask=uncertain".to_string()];
        let cfg = Config::load(None, &sets).unwrap();
        let bindings = KeyBindings::new(&cfg.feedback).unwrap();
        let action = |k: u64, h: f64, h_known: f64| {
            let t = 1_000_000_000 + k * PERIOD_NS;
            Action {
                header: Header::new(k, t, t + 1000),
                mu: [0.01; MAX_JOINTS],
                sigma: [0.2; MAX_JOINTS],
                h: [h; MAX_JOINTS],
                h_known: [h_known; MAX_JOINTS],
                joints: 1,
                ..Default::default()
            }
        };
        let mut s = DashboardState::new(&cfg, "demo");
        s.on_action(&action(0, 0.25, 1.0));
        s.on_press(1.0);
        let screen = draw(&s, &Chrome::keyboard(&bindings), 120, 40);
        assert_eq!(value(&screen, MODEL_LABEL), "+0.250 (unsure)");
        assert_eq!(value(&screen, ASK_LABEL), "wanted here");
        assert_eq!(value(&screen, "  when asked"), "1 of 1");
        let text = screen.join("\n");
        assert!(text.contains(MODEL_LABEL) && text.contains("reward"), "the chart's legend: {text}");
        // Where H is sure it asks for nothing; a press there is not an asked one.
        s.on_action(&action(1, -0.4, 7.5));
        s.on_press(-0.5);
        let screen = draw(&s, &Chrome::keyboard(&bindings), 120, 40);
        assert_eq!(value(&screen, MODEL_LABEL), "-0.400 (sure)");
        assert_eq!(value(&screen, ASK_LABEL), "not needed here");
        assert_eq!(value(&screen, "  when asked"), "1 of 2");
        assert_eq!(s.numbers().asked_ticks, 1);
        // A watcher sees the model's prediction too; without H the rows are not there.
        let screen = draw(&s, &Chrome::watch(), 120, 40);
        assert_eq!(value(&screen, MODEL_LABEL), "-0.400 (sure)");
        let plain = draw(&known_state(&Config::paper()), &Chrome::watch(), 120, 40).join("\n");
        assert!(!plain.contains(MODEL_LABEL) && !plain.contains("wanted"), "{plain}");
    }

    #[test]
    fn durations_read_as_in_the_latency_table() {
        assert_eq!(duration(104_000), "104 us");
        assert_eq!(duration(1_040_000), "1.04 ms");
    }
}
