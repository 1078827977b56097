//! The fleet screen: one row per robot on every host (pure: rows in, a ratatui frame out).
//!
//! ```
//! use frictionmon::fleet::screen::draw;
//! use frictionmon::fleet::view::FleetView;
//! use ratatui::{backend::TestBackend, Terminal};
//! let mut view = FleetView::default();
//! view.liveliness("frictiond/cell-a/arm1", true, 0);
//! let mut t = Terminal::new(TestBackend::new(110, 6)).unwrap();
//! t.draw(|f| draw(f, &view.rows())).unwrap();
//! let text: String = t.backend().buffer().content().iter().map(|c| c.symbol()).collect();
//! assert!(text.contains("cell-a") && text.contains("arm1"));
//! ```

use ratatui::layout::Constraint;
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::{Block, Borders, Cell, Row as TableRow, Table};
use ratatui::Frame;

use super::view::Row;

/// Column titles and widths.
const COLUMNS: [(&str, u16); 11] = [
    ("host", 12),
    ("robot", 16),
    ("alive", 5),
    ("state", 8),
    ("comp", 10),
    ("wake p99", 10),
    ("missed", 8),
    ("faults", 6),
    ("contacts", 8),
    ("E_fric/th", 9),
    ("rho min", 7),
];

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

/// Draws `rows` (q quits).
pub fn draw(frame: &mut Frame, rows: &[Row]) {
    let lines = rows.iter().map(|r| {
        let style = if !r.alive {
            Style::default().fg(Color::DarkGray)
        } else if r.faults > 0 || r.state == "FAULT" {
            Style::default().fg(Color::Red)
        } else if r.e_fric_ratio.is_some_and(|x| x >= 1.0) || r.contacts + r.collisions > 0 {
            Style::default().fg(Color::Yellow)
        } else {
            Style::default()
        };
        TableRow::new(vec![
            Cell::from(r.host.clone()),
            Cell::from(r.robot.clone()),
            Cell::from(if r.alive { "yes" } else { "no" }),
            Cell::from(r.state.clone()),
            Cell::from(r.compensation.clone()),
            Cell::from(
                r.wake_latency_p99_ns
                    .map_or("-".to_string(), |ns| format!("{:.1} us", ns as f64 * 1e-3)),
            ),
            Cell::from(r.missed_samples.to_string()),
            Cell::from(r.faults.to_string()),
            Cell::from((r.contacts + r.collisions).to_string()),
            Cell::from(opt(r.e_fric_ratio, 2)),
            Cell::from(opt(r.rho_min, 2)),
        ])
        .style(style)
    });
    let header = TableRow::new(COLUMNS.iter().map(|(t, _)| Cell::from(*t)))
        .style(Style::default().add_modifier(Modifier::BOLD));
    let table = Table::new(lines, COLUMNS.iter().map(|(_, w)| Constraint::Length(*w)))
        .header(header)
        .block(Block::default().borders(Borders::ALL).title(format!(
            " frictionmon fleet: {} robot(s), q quits ",
            rows.len()
        )));
    frame.render_widget(table, frame.area());
}
