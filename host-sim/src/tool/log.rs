//! `log --out FILE.csv`: the node's control traffic as CSV, one row per control step (one
//! `TorqueCommand`), in the layout `host-sim ident --input` reads (`t` [s], `q` [rad], `qd`
//! [rad/s], `tau` [N m] of joint 1), then the other joints (`q_2`, `qd_2`, `tau_2`, ... in rad
//! or m, rad/s or m/s, N m or N by the joint's kind), the sample's `seq`, and the telemetry of
//! that step when the node sent one (`u` [m/s], `e_u` [m/s], `lambda` [N], `e_lambda` [N],
//! `saturated` [bit flags]; empty otherwise). `t = k T_c` with k the step counted from the
//! 4-bit sample seq (a gap of up to 15 steps keeps its place on the grid).
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use firmware::protocol::spec::JointQuantity;
use firmware::protocol::{JointState, Message, Node, Profile, Telemetry, MAX_JOINTS};

use super::link::Link;

/// The CSV header and the unit of each column, for `profile`'s joints.
pub fn columns(profile: &Profile) -> Vec<(String, &'static str)> {
    let mut cols = vec![("t".to_owned(), "s")];
    for (i, kind) in profile.joints.iter().enumerate() {
        let sfx = if i == 0 {
            String::new()
        } else {
            format!("_{}", i + 1)
        };
        cols.push((format!("q{sfx}"), JointQuantity::Position.unit(*kind)));
        cols.push((format!("qd{sfx}"), JointQuantity::Velocity.unit(*kind)));
        cols.push((format!("tau{sfx}"), JointQuantity::Effort.unit(*kind)));
    }
    cols.push(("seq".to_owned(), ""));
    if profile.telemetry {
        for (n, u) in [
            ("u", "m/s"),
            ("e_u", "m/s"),
            ("lambda", "N"),
            ("e_lambda", "N"),
            ("saturated", ""),
        ] {
            cols.push((n.to_owned(), u));
        }
    }
    cols
}

/// What a log run recorded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogStats {
    /// Rows written (control steps with all joint states of their sample).
    pub rows: u64,
    /// Torque commands whose sample's joint states were not all seen (not written).
    pub incomplete: u64,
    /// Rows with telemetry.
    pub telemetry: u64,
}

/// Records `duration` (`None`: until Ctrl-C) of traffic into `out`; `t_c` is the control
/// period.
pub fn record(
    link: &mut Link,
    profile: &Profile,
    t_c: f64,
    duration: Option<Duration>,
    out: &Path,
) -> Result<LogStats> {
    let mut w =
        csv::Writer::from_path(out).with_context(|| format!("cannot write {}", out.display()))?;
    let cols = columns(profile);
    w.write_record(cols.iter().map(|(n, _)| n.as_str()))?;
    let joints = profile.joints.len();
    // the joint states of each of the 16 sample seqs, per joint
    let mut pending: [[Option<JointState>; 16]; MAX_JOINTS] = [[None; 16]; MAX_JOINTS];
    let mut telemetry: Option<Telemetry> = None;
    let (mut k, mut last_seq) = (0u64, None::<u8>);
    let mut stats = LogStats::default();
    let deadline = duration.and_then(|d| Instant::now().checked_add(d));
    // the wait of one receive: what is left, or a second at a time without an end
    let left = || {
        deadline.map_or(Duration::from_secs(1), |d| {
            d.saturating_duration_since(Instant::now())
        })
    };
    let result = (|| -> Result<()> {
        loop {
            let Some(s) = link.next(left())? else {
                if deadline.is_some() {
                    break;
                }
                continue;
            };
            match (s.from, s.msg) {
                (Node::Joint(i), Message::JointState(js)) => {
                    if let Some(p) = pending.get_mut(usize::from(i)) {
                        p[usize::from(js.seq & 15)] = Some(js);
                    }
                }
                (Node::Controller, Message::Telemetry(t)) => telemetry = Some(t),
                (Node::Controller, Message::Torque(t)) => {
                    let seq = usize::from(t.seq & 15);
                    let states: Vec<Option<JointState>> = pending
                        .iter_mut()
                        .take(joints)
                        .map(|p| p[seq].take())
                        .collect();
                    if states.iter().any(Option::is_none) {
                        // a zero torque after a stop or fault answers no sample
                        stats.incomplete += 1;
                        continue;
                    }
                    k += match last_seq {
                        None => 0,
                        Some(l) => match (t.seq.wrapping_sub(l)) & 15 {
                            0 => 16,
                            d => u64::from(d),
                        },
                    };
                    last_seq = Some(t.seq);
                    #[allow(clippy::cast_precision_loss)]
                    let mut row = vec![format!("{}", k as f64 * t_c)];
                    for (js, tau) in states.iter().flatten().zip(t.tau) {
                        row.extend([js.q.to_string(), js.qdot.to_string(), tau.to_string()]);
                    }
                    row.push(t.seq.to_string());
                    if profile.telemetry {
                        match telemetry.take() {
                            Some(tl) => {
                                stats.telemetry += 1;
                                row.extend([
                                    tl.u.to_string(),
                                    tl.e_u.to_string(),
                                    tl.lambda.to_string(),
                                    tl.e_lambda.to_string(),
                                    tl.saturated.to_string(),
                                ]);
                            }
                            None => row.extend(std::iter::repeat_n(String::new(), 5)),
                        }
                    }
                    w.write_record(&row)?;
                    stats.rows += 1;
                }
                _ => {}
            }
            if left().is_zero() && deadline.is_some() {
                break;
            }
        }
        Ok(())
    })();
    w.flush()
        .with_context(|| format!("cannot write {}", out.display()))?;
    result.map(|()| stats)
}
