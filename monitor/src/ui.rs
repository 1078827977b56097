//! Rendering of the view model: pure functions of a [`Model`] and a [`UiState`] into a ratatui
//! `Frame` (no clock, no I/O: the model carries the receive time), and the plain status line.
//!
//! Screen (from the top): header (robot, daemon state, compensation, measured and nominal rate,
//! timing mode, uptime, the degraded flag in white on red), loop timing over the window (wake
//! latency, compute time and sample age p50 / p99 / p99.9 / max; overruns, missed, rejected,
//! allocations) beside the wake-latency histogram, the joint table (tau_f_hat, model friction;
//! over the window of cycles that ran the controller the largest E_fric against its threshold,
//! the smallest rho, the largest position error in mdeg; the identified Coulomb friction over its
//! calibrated value with its 30 s trend, yellow beyond the drift alert), sparklines of friction
//! energy and tracking error of the selected joint, and the key line. Below 34 rows the same
//! content is packed tighter (the histogram becomes one line of bars); below 60 x 16 a notice
//! asks for a larger terminal. Without a running daemon the waiting screen replaces all of it.

use frictiond_contract::histogram::{bucket_lower_ns, difference};
use frictiond_contract::topic::Topic;
use frictiond_contract::{
    Histogram, LoopStats, HIST_BUCKETS, MAX_JOINTS, STATE_ACTIVE, STATE_FAULT, STATE_INIT,
};
use frictiond_ipc::services::service_name;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Bar, BarChart, BarGroup, Block, Borders, Cell, Paragraph, Row, Sparkline, Table,
};
use ratatui::Frame;

use crate::friction::{drift_motors, fmt_ratio, ratio};
use crate::model::{Counter, Counters, Dist, Link, Model, Window, BIN_NS};
use crate::names::{
    compensation_name, degraded_reasons, fault_names, fmt_ns, fmt_ns_ascii, fmt_opt_ns, fmt_uptime,
    policy_name, state_name, timing_name,
};
use frictiond_contract::PACING_LOCKED;

/// What the user chose: the selected joint and whether the display is frozen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UiState {
    /// Selected joint, 0-based.
    pub selected: usize,
    /// Display frozen (the shell keeps folding, and shows a copy).
    pub paused: bool,
}

impl UiState {
    /// Next joint (`j`), wrapping within `n` joints.
    pub fn next_joint(&mut self, n: usize) {
        if n > 0 {
            self.selected = (self.selected + 1) % n;
        }
    }

    /// Previous joint (`k`), wrapping within `n` joints.
    pub fn prev_joint(&mut self, n: usize) {
        if n > 0 {
            self.selected = (self.selected + n - 1) % n;
        }
    }
}

/// Smallest terminal the monitor draws into [columns, rows].
pub const MIN_SIZE: (u16, u16) = (60, 16);
/// From this height on, the roomy layout.
const ROOMY_ROWS: u16 = 34;
/// From this width on, the histogram sits beside the timing table.
const WIDE_COLS: u16 = 113;
/// The timing table's width beside the histogram.
const TIMING_TABLE_COLS: u16 = 64;

const DIM: Style = Style::new().fg(Color::DarkGray);
const LABEL: Style = Style::new().fg(Color::Gray);
const BAD: Style = Style::new().fg(Color::Red).add_modifier(Modifier::BOLD);
const WARN: Style = Style::new().fg(Color::Yellow);
const GOOD: Style = Style::new().fg(Color::Green);
const DEGRADED: Style = Style::new()
    .fg(Color::White)
    .bg(Color::Red)
    .add_modifier(Modifier::BOLD);

/// Draws the whole screen.
pub fn draw(frame: &mut Frame, m: &Model, ui: &UiState) {
    let area = frame.area();
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        let text = format!(
            "frictionmon: terminal {}x{} too small (need {}x{}); q quits",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        );
        frame.render_widget(
            Paragraph::new(text).wrap(ratatui::widgets::Wrap { trim: true }),
            area,
        );
        return;
    }
    match m.link() {
        Link::Waiting { last_seen_ago_ns } => draw_waiting(frame, area, m, last_seen_ago_ns),
        Link::Live => draw_live(frame, area, m, ui),
    }
}

fn draw_waiting(frame: &mut Frame, area: Rect, m: &Model, last_seen_ago_ns: Option<u64>) {
    let robot = m.robot();
    let service = service_name(robot, Topic::Stats).map_or_else(|_| "?".into(), |n| n.to_string());
    let mut lines = vec![
        Line::from(Span::styled(
            "waiting for frictiond",
            WARN.add_modifier(Modifier::BOLD),
        )),
        Line::default(),
        Line::from(format!("robot {robot}: no LoopStats arriving on {service}")),
    ];
    match (last_seen_ago_ns, m.stats()) {
        (Some(ago), Some(s)) => {
            lines.push(Line::from(format!(
                "last LoopStats {} ago: state {}, cycles {}, uptime {}",
                fmt_ns(ago),
                state_name(s.state),
                s.cycles,
                fmt_uptime(s.stamp_ns.saturating_sub(s.start_ns))
            )));
        }
        _ => lines.push(Line::from("no daemon seen since the monitor started")),
    }
    lines.push(Line::default());
    lines.push(Line::from(Span::styled(
        format!("start one: frictiond run --config config/dlr-medical.toml --robot {robot}"),
        LABEL,
    )));
    lines.push(Line::from(Span::styled(
        "the monitor reconnects by itself; q quits",
        DIM,
    )));
    let block = Block::bordered().title(format!(" frictionmon · robot {robot} "));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let h = lines.len() as u16;
    let [_, mid, _] = Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(h),
        Constraint::Fill(1),
    ])
    .areas(inner);
    frame.render_widget(Paragraph::new(lines).alignment(Alignment::Center), mid);
}

fn draw_live(frame: &mut Frame, area: Rect, m: &Model, ui: &UiState) {
    let roomy = area.height >= ROOMY_ROWS;
    let n = m.n_joints().max(1) as u16;
    let window = m.window();
    // Roomy: the timing box has a line for each line of counters (at least 3), and one for the
    // telemetry rate, below its borders and the table's 4 lines.
    let timing_rows = if roomy {
        let table = if area.width >= WIDE_COLS {
            TIMING_TABLE_COLS
        } else {
            area.width
        };
        let counters = counter_lines(m, window.as_ref(), table.saturating_sub(2)).len();
        7 + (counters as u16).max(3)
    } else {
        9
    };
    let [header, timing, joints, sparks, footer] = Layout::vertical([
        Constraint::Length(if roomy { 4 } else { 2 }),
        Constraint::Length(timing_rows),
        Constraint::Length(if roomy { n + 3 } else { n + 2 }),
        Constraint::Min(3),
        Constraint::Length(1),
    ])
    .areas(area);
    draw_header(frame, header, m, window.as_ref(), roomy);
    draw_timing(frame, timing, m, window.as_ref(), roomy);
    draw_joints(frame, joints, m, ui, roomy);
    draw_sparklines(frame, sparks, m, ui, roomy);
    draw_footer(frame, footer, m, ui);
}

fn state_style(code: u32) -> Style {
    match code {
        STATE_ACTIVE => GOOD.add_modifier(Modifier::BOLD),
        STATE_INIT => WARN.add_modifier(Modifier::BOLD),
        STATE_FAULT => BAD,
        _ => BAD,
    }
}

fn sep() -> Span<'static> {
    Span::styled(" │ ", DIM)
}

fn draw_header(frame: &mut Frame, area: Rect, m: &Model, w: Option<&Window>, roomy: bool) {
    let s = m.stats();
    let state = m.state().unwrap_or(STATE_INIT);
    let mut state_text = state_name(state).into_owned();
    if let Some(t) = m.telemetry().filter(|t| t.fault != 0) {
        state_text.push_str(&format!(" ({})", fault_names(t.fault).join(",")));
    }
    // Narrow terminals get the same facts with shorter labels.
    let narrow = area.width < 110;
    let nominal = if narrow { "" } else { "nominal " };
    let rate = match (w.and_then(Window::rate_hz), m.nominal_rate_hz()) {
        (Some(r), Some(nom)) => format!("{r:.1} Hz ({nominal}{nom:.0})"),
        (None, Some(nom)) => format!("- Hz ({nominal}{nom:.0})"),
        _ => "- Hz".into(),
    };
    let label = |l: &'static str| if narrow { "" } else { l };
    let mut l1 = vec![
        Span::styled(
            format!("robot {}", m.robot()),
            Style::new().add_modifier(Modifier::BOLD),
        ),
        sep(),
        Span::styled(state_text, state_style(state)),
        sep(),
        Span::raw(format!(
            "{}{}",
            label("compensation "),
            s.map_or("-".into(), |s| compensation_name(s.compensation))
        )),
        sep(),
        Span::raw(rate),
        sep(),
        Span::raw(format!(
            "{}{}",
            label("timing "),
            s.map_or("-".into(), |s| if s.pacing == PACING_LOCKED {
                format!("{} (phase locked)", timing_name(s.timing))
            } else {
                timing_name(s.timing).into_owned()
            })
        )),
        sep(),
        Span::raw(format!(
            "up {}",
            m.uptime_ns().map_or("-".into(), fmt_uptime)
        )),
    ];
    if m.restarts() > 0 {
        l1.push(sep());
        l1.push(Span::styled(format!("restarts {}", m.restarts()), WARN));
    }
    let l2 = rt_line(s);
    let lines = vec![Line::from(l1), l2];
    if roomy {
        let block = Block::bordered().title(format!(" frictionmon · robot {} ", m.robot()));
        frame.render_widget(Paragraph::new(lines).block(block), area);
    } else {
        frame.render_widget(Paragraph::new(lines), area);
    }
}

fn rt_line(s: Option<&LoopStats>) -> Line<'static> {
    let Some(s) = s else {
        return Line::from(Span::styled("RT: -", DIM));
    };
    let cpu = if s.rt_cpu < 0 {
        "not pinned".to_string()
    } else {
        format!("cpu {}", s.rt_cpu)
    };
    let what = format!(
        "{cpu} · {} {} · memory {}",
        policy_name(s.rt_policy),
        s.rt_priority,
        if s.rt_memory_locked == 1 {
            "locked"
        } else {
            "not locked"
        }
    );
    if s.rt_degraded != 0 {
        Line::from(vec![
            Span::styled(
                format!(" DEGRADED: {} ", degraded_reasons(s.rt_degraded).join(", ")),
                DEGRADED,
            ),
            Span::raw(format!("  {what}")),
        ])
    } else {
        Line::from(vec![
            Span::styled("RT ok", GOOD),
            Span::raw(format!(": {what}")),
        ])
    }
}

fn dist_cells(name: &'static str, d: &Dist) -> Row<'static> {
    let c = |v: Option<u64>| Cell::from(Line::from(fmt_opt_ns(v)).alignment(Alignment::Right));
    Row::new(vec![
        Cell::from(Span::styled(name, LABEL)),
        c(d.p50_ns),
        c(d.p99_ns),
        c(d.p999_ns),
        c(d.max_ns),
    ])
}

fn count_span(label: &str, total: u64, window: u64, bad_if_nonzero: bool) -> Vec<Span<'static>> {
    let style = if bad_if_nonzero && window > 0 {
        BAD
    } else if bad_if_nonzero && total > 0 {
        WARN
    } else {
        Style::new()
    };
    let window = if window > 0 {
        format!(" (+{window})  ")
    } else {
        "  ".into()
    };
    vec![
        Span::styled(format!("{label} "), LABEL),
        Span::styled(total.to_string(), style),
        Span::styled(window, DIM),
    ]
}

/// Groups of spans packed into lines of at most `width` columns, a group never split.
fn flow(groups: Vec<Vec<Span<'static>>>, width: u16) -> Vec<Line<'static>> {
    let mut lines = vec![Line::default()];
    let mut used = 0;
    for g in groups {
        let w: usize = g.iter().map(|s| s.content.chars().count()).sum();
        if used > 0 && used + w > usize::from(width) {
            lines.push(Line::default());
            used = 0;
        }
        used += w;
        if let Some(l) = lines.last_mut() {
            l.spans.extend(g);
        }
    }
    lines
}

fn window_title(w: Option<&Window>) -> String {
    match w {
        Some(w) if w.since_start => format!("since start, {:.1} s", w.span_ns as f64 / 1e9),
        Some(w) => format!("last {:.1} s", w.span_ns as f64 / 1e9),
        None => "no data".into(),
    }
}

/// The contract's LoopStats counters, total and (+window), flowed into lines of `width`
/// columns: those that counted something, anomalies in warning colours; the ones still at 0
/// summed up in one word (the contract's table grows, the screen does not).
fn counter_lines(m: &Model, w: Option<&Window>, width: u16) -> Vec<Line<'static>> {
    let totals = m.stats().map(|s| Counters::between(s, None));
    let mut groups = Vec::new();
    let mut quiet = 0;
    for (i, c) in totals.iter().flat_map(|t| t.0.iter().enumerate()) {
        if c.total() == 0 {
            quiet += 1;
            continue;
        }
        let win = w.and_then(|w| w.counts.0.get(i)).map_or(0, Counter::total);
        let mut g = count_span(&c.label(), c.total(), win, c.is_anomaly());
        for (k, n) in c
            .values
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0 && c.field.len > 0)
        {
            g.push(Span::styled(
                format!("{} {n}  ", c.field.entry_name(k)),
                WARN,
            ));
        }
        groups.push(g);
    }
    if quiet > 0 {
        groups.push(vec![Span::styled(
            format!("{quiet} more counters 0  "),
            DIM,
        )]);
    }
    flow(groups, width)
}

fn draw_timing(frame: &mut Frame, area: Rect, m: &Model, w: Option<&Window>, roomy: bool) {
    let (table_area, hist_area) = if area.width >= WIDE_COLS {
        let [a, b] =
            Layout::horizontal([Constraint::Length(TIMING_TABLE_COLS), Constraint::Fill(1)])
                .areas(area);
        (a, Some(b))
    } else {
        (area, None)
    };
    let block = Block::bordered().title(format!(
        " loop timing · {} · (+n) in window ",
        window_title(w)
    ));
    let inner = block.inner(table_area);
    frame.render_widget(block, table_area);
    let empty = Dist::default();
    let (wake, compute, age) =
        w.map_or((empty, empty, empty), |w| (w.wake, w.compute, w.sample_age));
    let rows = vec![
        dist_cells("wake latency", &wake),
        dist_cells("compute", &compute),
        dist_cells("sample age", &age),
    ];
    let header = Row::new(["", "p50", "p99", "p99.9", "max"].map(|h| {
        Cell::from(
            Line::from(Span::styled(h, LABEL.add_modifier(Modifier::BOLD))).alignment(
                if h.is_empty() {
                    Alignment::Left
                } else {
                    Alignment::Right
                },
            ),
        )
    }));
    let widths = [
        Constraint::Length(12),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(10),
    ];
    let [table, counts] =
        Layout::vertical([Constraint::Length(4), Constraint::Fill(1)]).areas(inner);
    frame.render_widget(Table::new(rows, widths).header(header), table);

    let mut lines = counter_lines(m, w, counts.width);
    if roomy {
        lines.push(Line::from(vec![
            Span::styled("telemetry ", LABEL),
            Span::raw(
                m.telemetry_rate_hz()
                    .map_or("-".into(), |r| format!("{r:.0}/s")),
            ),
            Span::styled(format!("  received {}  ", m.telemetry_received()), DIM),
        ]));
    }
    if hist_area.is_none() {
        // Narrow: the histogram as one line of bars at the end of the last line, or on a line
        // of its own when it does not fit there.
        let hist = w.map(|_| wake_window_hist(m)).unwrap_or_default();
        let spans = vec![
            Span::styled("wake ", LABEL),
            Span::styled("0 ", DIM),
            Span::styled(hist_line(&hist), GOOD),
            Span::styled(" 1m+", DIM),
        ];
        let width: usize = spans.iter().map(Span::width).sum();
        match lines.last_mut() {
            Some(last) if last.width() + width <= usize::from(counts.width) => {
                last.spans.extend(spans);
            }
            _ => lines.push(Line::from(spans)),
        }
    }
    frame.render_widget(Paragraph::new(lines), counts);
    if let Some(h) = hist_area {
        draw_histogram(frame, h, m, w);
    }
}

/// Groups of the displayed wake-latency histogram: [0, 1024 ns), then one per power of two
/// [2^e, 2^(e+1)) ns for e = 10..19, then everything from 2^20 ns (1.05 ms) on. The edges are
/// contract bucket edges, so every bucket falls in exactly one group.
pub const HIST_GROUPS: usize = 12;
const HIST_GROUP_LABELS: [&str; HIST_GROUPS] = [
    "<1µ", "1µ", "2µ", "4µ", "8µ", "16µ", "33µ", "66µ", "131", "262", "524", "1m+",
];

/// Counts of a histogram per display group ([`HIST_GROUPS`]).
pub fn group_counts(h: &Histogram) -> [u64; HIST_GROUPS] {
    let mut out = [0u64; HIST_GROUPS];
    for (i, &c) in h.buckets.iter().enumerate().take(HIST_BUCKETS) {
        let lo = bucket_lower_ns(i);
        let g = if lo < 1024 {
            0
        } else {
            ((63 - lo.leading_zeros()) as usize - 9).min(HIST_GROUPS - 1)
        };
        out[g] += c;
    }
    out
}

/// The wake-latency histogram of the model's window, by display group.
fn wake_window_hist(m: &Model) -> [u64; HIST_GROUPS] {
    match (m.stats(), m.window_base()) {
        (Some(n), Some(b)) => group_counts(&difference(&n.wake_latency, &b.wake_latency)),
        (Some(n), None) => group_counts(&n.wake_latency),
        _ => [0; HIST_GROUPS],
    }
}

/// One character per value: a bar of eight levels for a height from 0 to 1 (clamped), blank
/// for `None`.
fn bar_chars(heights: impl Iterator<Item = Option<f64>>) -> String {
    const LEVELS: [char; 8] = ['▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    heights
        .map(|h| match h.filter(|h| !h.is_nan()) {
            Some(h) => LEVELS[(h.clamp(0.0, 1.0) * 7.0).round() as usize],
            None => ' ',
        })
        .collect()
}

/// One line of bars, log scale, blank for empty groups.
fn hist_line(counts: &[u64; HIST_GROUPS]) -> String {
    let top = counts.iter().copied().max().unwrap_or(0);
    bar_chars(counts.iter().map(|&c| {
        (c > 0 && top > 0).then(|| (c as f64 + 1.0).log10() / (top as f64 + 1.0).log10())
    }))
}

fn compact_count(c: u64) -> String {
    match c {
        0..=9_999 => c.to_string(),
        10_000..=999_999 => format!("{}k", c / 1000),
        _ => format!("{}M", c / 1_000_000),
    }
}

fn draw_histogram(frame: &mut Frame, area: Rect, m: &Model, w: Option<&Window>) {
    let block = Block::bordered().title(format!(
        " wake latency [µs] · {} · log height ",
        window_title(w)
    ));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let counts = if w.is_some() {
        wake_window_hist(m)
    } else {
        [0; HIST_GROUPS]
    };
    let gaps = HIST_GROUPS as u16 - 1;
    let bar_width = (inner.width.saturating_sub(gaps) / HIST_GROUPS as u16).max(1);
    let bars: Vec<Bar> = counts
        .iter()
        .zip(HIST_GROUP_LABELS)
        .map(|(&c, label)| {
            let height = ((c as f64 + 1.0).log10() * 100.0).round() as u64;
            Bar::default()
                .value(height)
                .text_value(if c == 0 {
                    String::new()
                } else {
                    compact_count(c)
                })
                .label(Line::from(label))
        })
        .collect();
    let top = counts
        .iter()
        .map(|&c| ((c as f64 + 1.0).log10() * 100.0).round() as u64)
        .max();
    let chart = BarChart::default()
        .data(BarGroup::default().bars(&bars))
        .bar_width(bar_width)
        .bar_gap(1)
        .max(top.unwrap_or(1).max(1))
        .bar_style(GOOD)
        .value_style(Style::new().fg(Color::Black).bg(Color::Green));
    frame.render_widget(chart, inner);
}

fn fmt_f(v: f64, prec: usize, signed: bool) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if signed {
        format!("{v:+.prec$}")
    } else {
        format!("{v:.prec$}")
    }
}

/// The joint table's columns in display order: header, width, and the rank in which they are
/// kept as the screen narrows (0 first; the lowest ranks go first). The friction trend's width
/// is its least: it takes what the others leave, up to [`FRICTION_MAX_WIDTH`].
const JOINT_COLUMNS: [(&str, u16, u8); 11] = [
    ("joint", 6, 0),
    ("tau_f_hat Nm", 12, 1),
    ("model Nm", 10, 2),
    ("E max J", 10, 3),
    ("threshold J", 11, 8),
    ("E/thr", 6, 4),
    ("rho min", 7, 5),
    ("err mdeg", 10, 6),
    ("resid Nm", 9, 9),
    ("ext Nm", 9, 10),
    (FRICTION_HEADER, 10, 7),
];
/// The friction trend's column (the last of [`JOINT_COLUMNS`]): `1.23x` and its bars.
const FRICTION_COLUMN: usize = JOINT_COLUMNS.len() - 1;
/// Its header.
const FRICTION_HEADER: &str = "f_c/cal";
/// The friction trend's widest column (30 bars: 1 s each).
const FRICTION_MAX_WIDTH: u16 = 36;

/// The indices of [`JOINT_COLUMNS`] that fit into `width` (one column of space between two),
/// in display order, and the friction trend's width.
fn joint_columns(width: u16) -> (Vec<usize>, u16) {
    let mut by_rank: Vec<usize> = (0..JOINT_COLUMNS.len()).collect();
    by_rank.sort_by_key(|&c| JOINT_COLUMNS[c].2);
    let mut used = 0u16;
    let mut kept = Vec::new();
    for c in by_rank {
        let need = JOINT_COLUMNS[c].1 + u16::from(!kept.is_empty());
        if used + need > width {
            break;
        }
        used += need;
        kept.push(c);
    }
    kept.sort_unstable();
    let least = JOINT_COLUMNS[FRICTION_COLUMN].1;
    (kept, (least + width - used).min(FRICTION_MAX_WIDTH))
}

fn draw_joints(frame: &mut Frame, area: Rect, m: &Model, ui: &UiState, roomy: bool) {
    let borders = if roomy { Borders::ALL } else { Borders::TOP };
    // The link side's reaction and the link in contact, while there is one.
    let contact = m
        .telemetry()
        .filter(|t| t.contact != 0 || t.reaction != frictiond_contract::REACTION_NONE)
        .map_or(String::new(), |t| {
            format!(
                "· contact link {} reaction {} ",
                t.contact_link,
                crate::names::reaction_name(t.reaction)
            )
        });
    let block = Block::default().borders(borders).title(format!(
        " joints · E, rho, error, model residual: extremes over the window · j/k select \
         {contact}· f_c identified/calibrated, 30 s "
    ));
    let inner = block.inner(area);
    let (columns, friction_width) = joint_columns(inner.width);
    let header = Row::new(columns.iter().map(|&c| {
        let h = JOINT_COLUMNS[c].0;
        Cell::from(
            Line::from(Span::styled(h, LABEL.add_modifier(Modifier::BOLD))).alignment(
                if h == "joint" || h == FRICTION_HEADER {
                    Alignment::Left
                } else {
                    Alignment::Right
                },
            ),
        )
    }));
    let right = |s: String, st: Style| {
        Cell::from(Line::from(Span::styled(s, st)).alignment(Alignment::Right))
    };
    // The trend's bars span the alert: empty at 1 - fraction, full at 1 + fraction (no bars
    // without one; frictiond's configuration requires it).
    let alert = m
        .stats()
        .map(|s| s.friction_drift_fraction)
        .filter(|f| f.is_finite() && *f > 0.0);
    let bars = usize::from(friction_width.saturating_sub(6));
    let rows: Vec<Row> = m
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let ratio = j.threshold_j.filter(|t| *t > 0.0).map(|t| j.e_fric_j / t);
            let ratio_style = match ratio {
                Some(r) if r >= 1.0 => BAD,
                Some(r) if r >= 0.5 => WARN,
                _ => Style::new(),
            };
            let rho_style = if j.rho < 1.0 { WARN } else { Style::new() };
            let marker = if i == ui.selected { "▶" } else { " " };
            let trend = m.friction_trend(i, bars).into_iter().map(|r| {
                let a = alert?;
                r.map(|r| (r - (1.0 - a)) / (2.0 * a))
            });
            let (drift_text, drift_bars) = if j.friction_drift {
                (WARN, WARN)
            } else {
                (Style::new(), GOOD)
            };
            let mut cells = vec![
                Cell::from(format!("{marker} {}", i + 1)),
                right(fmt_f(j.tau_f_hat_nm, 3, true), Style::new()),
                right(fmt_f(j.tau_f_model_nm, 3, true), Style::new()),
                right(fmt_f(j.e_fric_j, 5, false), ratio_style),
                right(
                    j.threshold_j.map_or("-".into(), |t| fmt_f(t, 5, false)),
                    DIM,
                ),
                right(
                    ratio.map_or("-".into(), |r| format!("{:.0}%", r * 100.0)),
                    ratio_style,
                ),
                right(fmt_f(j.rho, 2, false), rho_style),
                right(fmt_f(j.err_mdeg, 2, false), Style::new()),
                right(fmt_f(j.residual_nm, 2, false), Style::new()),
                right(
                    fmt_f(j.tau_ext_nm, 2, true),
                    if j.collision {
                        BAD
                    } else if j.contact {
                        WARN
                    } else {
                        Style::new()
                    },
                ),
                Cell::from(Line::from(vec![
                    Span::styled(format!("{:<6}", fmt_ratio(j.f_c_ratio)), drift_text),
                    Span::styled(bar_chars(trend), drift_bars),
                ])),
            ];
            let row = Row::new(columns.iter().map(|&c| std::mem::take(&mut cells[c])));
            if i == ui.selected {
                row.style(Style::new().add_modifier(Modifier::REVERSED))
            } else {
                row
            }
        })
        .collect();
    let widths: Vec<Constraint> = columns
        .iter()
        .map(|&c| {
            Constraint::Length(if c == FRICTION_COLUMN {
                friction_width
            } else {
                JOINT_COLUMNS[c].1
            })
        })
        .collect();
    frame.render_widget(Table::new(rows, widths).header(header).block(block), area);
}

/// `values` with absent bars in front, so the newest value is at the right edge.
fn right_aligned(values: impl ExactSizeIterator<Item = u64>, width: usize) -> Vec<Option<u64>> {
    let pad = width.saturating_sub(values.len());
    std::iter::repeat_n(None, pad)
        .chain(values.map(Some))
        .collect()
}

fn draw_sparklines(frame: &mut Frame, area: Rect, m: &Model, ui: &UiState, roomy: bool) {
    let (a, b) = if roomy {
        let [a, b] = Layout::vertical([Constraint::Fill(1), Constraint::Fill(1)]).areas(area);
        (a, b)
    } else {
        let [a, b] = Layout::horizontal([Constraint::Fill(1), Constraint::Fill(1)]).areas(area);
        (a, b)
    };
    let borders = if roomy { Borders::ALL } else { Borders::TOP };
    let j = ui.selected.min(m.n_joints().saturating_sub(1));
    let threshold = m
        .stats()
        .map(|s| s.e_fric_threshold.get(j).copied().unwrap_or(0.0));
    let seconds = |n: usize| n as f64 * BIN_NS as f64 / 1e9;

    let inner_w = |r: Rect| {
        usize::from(if roomy {
            r.width.saturating_sub(2)
        } else {
            r.width
        })
    };
    let energy = m.energy_series(j, inner_w(a));
    let e_max = energy.iter().copied().fold(0.0f64, f64::max);
    let to_uj = |v: f64| (v.max(0.0) * 1e6).round() as u64;
    let e_data = right_aligned(energy.iter().map(|&v| to_uj(v)), inner_w(a));
    let scale = threshold
        .filter(|t| t.is_finite() && *t > 0.0)
        .map_or(e_max, |t| t.max(e_max));
    let full_scale = match threshold {
        Some(t) if scale <= t => format!("= threshold {}", fmt_f(t, 5, false)),
        _ => fmt_f(scale, 5, false),
    };
    let title = if roomy {
        format!(
            " E_fric joint {} [J] · last {:.1} s · max {} · full scale {full_scale} ",
            j + 1,
            seconds(energy.len()),
            fmt_f(e_max, 5, false),
        )
    } else {
        format!(" E_fric {} max {} J ", j + 1, fmt_f(e_max, 5, false))
    };
    let e_style = if threshold.is_some_and(|t| e_max >= t && t > 0.0) {
        BAD
    } else {
        GOOD
    };
    frame.render_widget(
        Sparkline::default()
            .block(Block::default().borders(borders).title(title))
            .data(&e_data)
            .max(to_uj(scale).max(1))
            .style(e_style),
        a,
    );

    let err = m.error_series(j, inner_w(b));
    let err_max = err.iter().copied().fold(0.0f64, f64::max);
    let to_udeg = |v: f64| (v.max(0.0) * 1e3).round() as u64;
    let err_data = right_aligned(err.iter().map(|&v| to_udeg(v)), inner_w(b));
    let title = if roomy {
        format!(
            " |q_d - q| joint {} [mdeg] · last {:.1} s · max {} ",
            j + 1,
            seconds(err.len()),
            fmt_f(err_max, 2, false)
        )
    } else {
        format!(
            " |q_d - q| {} max {} mdeg ",
            j + 1,
            fmt_f(err_max, 2, false)
        )
    };
    frame.render_widget(
        Sparkline::default()
            .block(Block::default().borders(borders).title(title))
            .data(&err_data)
            .max(to_udeg(err_max).max(1))
            .style(Style::new().fg(Color::Cyan)),
        b,
    );
}

fn draw_footer(frame: &mut Frame, area: Rect, m: &Model, ui: &UiState) {
    let mut spans = vec![
        Span::styled(" q", Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(" quit  "),
        Span::styled("p", Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(" pause  "),
        Span::styled("j/k", Style::new().add_modifier(Modifier::BOLD)),
        Span::raw(" joint  "),
    ];
    if ui.paused {
        spans.push(Span::styled(
            " PAUSED ",
            Style::new()
                .fg(Color::Black)
                .bg(Color::Yellow)
                .add_modifier(Modifier::BOLD),
        ));
        spans.push(Span::raw("  "));
    }
    spans.push(Span::styled(
        format!(
            "window {:.0} s · LoopStats received {}",
            m.window_ns() as f64 / 1e9,
            m.stats_received()
        ),
        DIM,
    ));
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
}

/// One plain-text status line, for stdout that is not a terminal (printed once per second).
pub fn status_line(m: &Model) -> String {
    let robot = m.robot();
    let s = match (m.link(), m.stats()) {
        (Link::Live, Some(s)) => s,
        (link, last) => {
            let seen = match (link, last) {
                (
                    Link::Waiting {
                        last_seen_ago_ns: Some(ago),
                    },
                    Some(s),
                ) => format!(
                    "; last LoopStats {} ago, state {}",
                    fmt_ns_ascii(ago),
                    state_name(s.state)
                ),
                _ => String::new(),
            };
            return format!(
                "frictionmon {robot}: waiting for frictiond (no LoopStats on frictiond/{robot}/stats{seen})"
            );
        }
    };
    let w = m.window();
    let d = |f: fn(&Window) -> Dist| w.as_ref().map(f).unwrap_or_default();
    let (wake, compute, age) = (d(|w| w.wake), d(|w| w.compute), d(|w| w.sample_age));
    let o = |v: Option<u64>| v.map_or_else(|| "-".to_string(), fmt_ns_ascii);
    let joints = m.joints();
    let worst_e = joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.e_fric_j.is_finite())
        .max_by(|a, b| a.1.e_fric_j.total_cmp(&b.1.e_fric_j));
    let worst_err = joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.err_mdeg.is_finite())
        .max_by(|a, b| a.1.err_mdeg.abs().total_cmp(&b.1.err_mdeg.abs()));
    let rho_min = joints.iter().map(|j| j.rho).fold(f64::INFINITY, f64::min);
    let mut line = format!(
        "frictionmon {robot}: {} {} {} Hz up {} | wake p50 {} p99 {} p99.9 {} max {} | compute p99 {} | age p99 {} | overruns {} missed {} rejected {} faults {} | alloc {} port {}",
        state_name(m.state().unwrap_or(s.state)),
        compensation_name(s.compensation),
        w.as_ref().and_then(Window::rate_hz).map_or("-".into(), |r| format!("{r:.1}")),
        fmt_uptime(s.stamp_ns.saturating_sub(s.start_ns)),
        o(wake.p50_ns),
        o(wake.p99_ns),
        o(wake.p999_ns),
        o(wake.max_ns),
        o(compute.p99_ns),
        o(age.p99_ns),
        s.overruns,
        s.missed_samples,
        s.rejected.iter().sum::<u64>(),
        s.faults,
        s.allocations,
        s.port_allocations,
    );
    if let Some((i, j)) = worst_e {
        line.push_str(&format!(
            " | E_fric max {:.5} J (joint {}, threshold {})",
            j.e_fric_j,
            i + 1,
            j.threshold_j.map_or("-".into(), |t| format!("{t:.5}"))
        ));
    }
    if rho_min.is_finite() {
        line.push_str(&format!(" rho min {rho_min:.2}"));
    }
    if let Some((i, j)) = worst_err {
        line.push_str(&format!(
            " | error max {:.3} mdeg (joint {})",
            j.err_mdeg.abs(),
            i + 1
        ));
    }
    if s.friction_drift != 0 {
        let motors: Vec<String> = drift_motors(s.friction_drift)
            .into_iter()
            .map(|motor| {
                let i = motor as usize - 1;
                let r = |hat: &[f64; MAX_JOINTS], cal: &[f64; MAX_JOINTS]| {
                    fmt_ratio(hat.get(i).zip(cal.get(i)).and_then(|(h, c)| ratio(*h, *c)))
                };
                format!(
                    "motor {motor} f_c {} f_v {}",
                    r(&s.f_c_hat, &s.f_c_calibrated),
                    r(&s.f_v_hat, &s.f_v_calibrated)
                )
            })
            .collect();
        line.push_str(&format!(
            " | friction drift beyond {:.0} %: {}",
            s.friction_drift_fraction * 100.0,
            motors.join(", ")
        ));
    }
    if s.rt_degraded != 0 {
        line.push_str(&format!(
            " | DEGRADED: {}",
            degraded_reasons(s.rt_degraded).join(",")
        ));
    }
    line
}
