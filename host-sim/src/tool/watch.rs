//! `watch`: a live terminal view of one node (ratatui): state, fault, refused-frame counters,
//! frame rates, joint states, the last torque, and sparklines of the telemetry (u, e_u, lambda,
//! e_lambda of the hybrid law (24)). `q`, Esc or Ctrl-C leaves it. `--once` collects for a
//! while and prints one frame as text, for scripts and tests.
use std::time::{Duration, Instant};

use anyhow::Result;
use ratatui::backend::{Backend, TestBackend};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Sparkline};
use ratatui::{Frame, Terminal};

use super::interrupt::{interrupted, raise, Interrupted};
use super::link::Link;
use super::monitor::{Monitor, CHANNELS};

/// Width and height of the `--once` frame.
pub const ONCE_SIZE: (u16, u16) = (100, 26);

/// Reads the bus into `m` for `wait`.
pub fn pump(link: &mut Link, m: &mut Monitor, wait: Duration) -> Result<()> {
    let deadline = Instant::now() + wait;
    while let Some(s) = link.next(deadline.saturating_duration_since(Instant::now()))? {
        m.see(&s);
        if Instant::now() >= deadline {
            break;
        }
    }
    Ok(())
}

/// Sparkline heights (0..=100) of `xs`, scaled between their min and max.
fn bars(xs: &[f32]) -> Vec<u64> {
    let (lo, hi) = xs
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    let span = hi - lo;
    xs.iter()
        .map(|&x| {
            if span > 0.0 {
                // in [0, 100] by construction
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let b = (1.0 + 99.0 * (x - lo) / span) as u64;
                b
            } else {
                50
            }
        })
        .collect()
}

/// Draws the view of `m` for node `node` on `iface`.
#[allow(clippy::cast_precision_loss)]
pub fn draw(f: &mut Frame, m: &Monitor, node: u8, iface: &str, units: &[&str; 3]) {
    let rows = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(5),
        Constraint::Min(8),
    ])
    .split(f.area());
    let dt = m.elapsed_s().max(1e-3);
    let c = m.counts;
    let status = match m.heartbeat {
        Some(h) => {
            let e = h.errors;
            vec![
                Line::from(format!(
                    "state {:?}   fault {:?}   protocol {}   heartbeat seq {}",
                    h.state,
                    h.fault,
                    firmware::protocol::PROTOCOL_VERSION,
                    h.seq
                )),
                Line::from(format!(
                    "refused frames: length {}  unknown id {}  version {}  value {}",
                    e.length, e.unknown_id, e.version, e.value
                )),
                Line::from(format!(
                    "frames/s: torque {:.0}  telemetry {:.0}  joint states {:.0}  force {:.0}  \
                     (saturated telemetry: {})",
                    c.torques as f64 / dt,
                    c.telemetry as f64 / dt,
                    c.joint_states as f64 / dt,
                    c.forces as f64 / dt,
                    c.saturated
                )),
            ]
        }
        None => vec![Line::from("no heartbeat yet")],
    };
    f.render_widget(
        Paragraph::new(status).block(Block::bordered().title(format!(
            " robot-tool watch: node {node} on {iface} ({dt:.1} s) "
        ))),
        rows[0],
    );
    let mut joints = Vec::new();
    for (i, j) in m.joints.iter().enumerate() {
        if let Some(j) = j {
            joints.push(format!("q{} {:+.6} qd{} {:+.4}", i + 1, j.q, i + 1, j.qdot));
        }
    }
    let tau = m.torque.map_or_else(
        || "no torque command".to_owned(),
        |t| {
            format!(
                "tau [{:+.3} {}, {:+.3} {}, {:+.3} {}] seq {}",
                t.tau[0], units[0], t.tau[1], units[1], t.tau[2], units[2], t.seq
            )
        },
    );
    f.render_widget(
        Paragraph::new(vec![Line::from(joints.join("   ")), Line::from(tau)])
            .block(Block::bordered().title(" joints ")),
        rows[1],
    );
    let spark = Layout::vertical([Constraint::Ratio(1, 4); 4]).split(rows[2]);
    for (i, ((name, unit), area)) in CHANNELS.iter().zip(spark.iter()).enumerate() {
        sparkline(f, m, i, name, unit, *area);
    }
}

fn sparkline(f: &mut Frame, m: &Monitor, i: usize, name: &str, unit: &str, area: Rect) {
    let xs = m.channel(i);
    let title = match xs.last() {
        Some(last) => {
            let (lo, hi) = xs
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &x| {
                    (l.min(x), h.max(x))
                });
            format!(" {name} = {last:+.5} {unit}  [{lo:+.5} .. {hi:+.5}] ")
        }
        None => format!(" {name}: no telemetry "),
    };
    let width = usize::from(area.width.saturating_sub(2));
    let tail = &xs[xs.len().saturating_sub(width)..];
    f.render_widget(
        Sparkline::default()
            .block(Block::bordered().title(title))
            .data(bars(tail)),
        area,
    );
}

/// The text of one frame of the view (`--once`).
pub fn render_text(m: &Monitor, node: u8, iface: &str, units: &[&str; 3]) -> Result<String> {
    let (w, h) = ONCE_SIZE;
    let mut t = Terminal::new(TestBackend::new(w, h))?;
    t.draw(|f| draw(f, m, node, iface, units))?;
    let buf = t.backend().buffer();
    let mut out = String::new();
    for y in 0..h {
        let line: String = (0..w).map(|x| buf[(x, y)].symbol().to_owned()).collect();
        out.push_str(line.trim_end());
        out.push('\n');
    }
    Ok(out)
}

/// The interactive view until `q`, Esc or Ctrl-C.
pub fn interactive(link: &mut Link, iface: &str, units: &[&str; 3]) -> Result<()> {
    use ratatui::crossterm::event::{self, Event, KeyCode, KeyModifiers};
    let mut terminal = ratatui::init();
    let mut m = Monitor::new();
    let result = (|| -> Result<()> {
        loop {
            pump(link, &mut m, Duration::from_millis(100))?;
            terminal.draw(|f| draw(f, &m, link.node_id(), iface, units))?;
            while event::poll(Duration::ZERO)? {
                if let Event::Key(k) = event::read()? {
                    let ctrl_c =
                        k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                    if ctrl_c {
                        raise();
                    }
                    if ctrl_c || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                        return Ok(());
                    }
                }
            }
            if interrupted() {
                return Ok(());
            }
        }
    })();
    ratatui::restore();
    let _ = terminal.backend_mut().flush();
    if interrupted() {
        return Err(Interrupted.into());
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tool::link::Seen;
    use firmware::protocol::{
        ErrorCounters, FaultCode, Heartbeat, Message, Node, NodeState, Telemetry,
    };

    #[test]
    fn one_frame_shows_state_counters_and_telemetry() {
        let mut m = Monitor::new();
        let at = Instant::now();
        m.see(&Seen {
            from: Node::Controller,
            msg: Message::Heartbeat(Heartbeat {
                state: NodeState::Run,
                fault: FaultCode::None,
                arm_token: 7,
                warnings: 0,
                ident_state: firmware::protocol::LinkIdentState::Idle,
                errors: ErrorCounters {
                    length: 0,
                    unknown_id: 3,
                    version: 0,
                    value: 1,
                },
                seq: 4,
            }),
            at,
        });
        for k in 0..50 {
            m.see(&Seen {
                from: Node::Controller,
                msg: Message::Telemetry(Telemetry {
                    u: 0.002 * k as f32,
                    e_u: 0.1 - 0.002 * k as f32,
                    lambda: 5.0,
                    e_lambda: 0.0,
                    saturated: 0,
                }),
                at,
            });
        }
        let text = render_text(&m, 1, "vcan0", &["N m", "N", ""]).unwrap();
        assert!(text.contains("state Run"), "{text}");
        assert!(text.contains("unknown id 3"), "{text}");
        assert!(text.contains("u = +0.09800 m/s"), "{text}");
        assert!(text.contains("lambda = +5.00000 N"), "{text}");
        assert_eq!(text.lines().count(), usize::from(ONCE_SIZE.1));
    }
}
