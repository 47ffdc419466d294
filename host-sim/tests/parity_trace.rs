//! The recorder of the parity trace (`host_sim::trace`, `docs/parity.md`): the recorded inputs
//! reproduce the in-process run bit for bit, survive encoding, and a wrong configuration is seen.
use host_sim::trace::format::Trace;
use host_sim::trace::{feedback_config, record, DEFAULT_PATH, DEFAULT_TICKS};

#[test]
fn a_recording_round_trips_through_the_file_format() {
    // `record` itself fails unless the replay gives the run's tau, lambda_fb and z bits.
    let rec = record(&feedback_config(DEFAULT_TICKS)).expect("record");
    assert_eq!(rec.ticks.len(), DEFAULT_TICKS as usize);
    let bytes = rec.encode();
    let trace = Trace::parse(&bytes).expect("parse");
    assert_eq!(*trace.header(), rec.header);
    let ticks: Vec<_> = trace.ticks().collect::<Result<_, _>>().expect("ticks");
    assert!(ticks == rec.ticks);
    assert_eq!(rec.first_torque_mismatch().expect("replay"), None);
}

#[test]
fn a_perturbed_gain_does_not_reproduce_the_run() {
    let mut rec = record(&feedback_config(100)).expect("record");
    rec.header.cfg.k_u = f32::from_bits(rec.header.cfg.k_u.to_bits() + 1);
    let first = rec.first_torque_mismatch().expect("replay");
    assert!(
        first.is_some(),
        "one ulp of k_u left every torque unchanged"
    );
}

#[test]
fn a_missing_input_is_caught() {
    // Without lambda(0^-) the first step uses lambda_d: the recording no longer replays.
    let mut rec = record(&feedback_config(10)).expect("record");
    rec.header.lambda_init = None;
    assert_eq!(rec.first_torque_mismatch().expect("replay"), Some(0));
}

/// The committed trace was recorded from the `feedback` scenario with the controller the scenario
/// builds now (inputs may differ once the plant changes; the configuration must not).
#[test]
fn committed_trace_has_the_feedback_configuration() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(DEFAULT_PATH);
    let bytes = std::fs::read(&path).expect("committed trace");
    let trace = Trace::parse(&bytes).expect("parse");
    let fresh = record(&feedback_config(DEFAULT_TICKS)).expect("record");
    let (h, f) = (trace.header(), &fresh.header);
    assert_eq!((h.ticks, h.arm, h.cfg), (f.ticks, f.arm, f.cfg));
}

/// The RRP recorder (`host_sim::trace_rrp`): `record` fails unless the replay gives the run's
/// torques bit for bit; the encoding round-trips; one ulp of a gain no longer reproduces it.
#[test]
fn an_rrp_recording_round_trips_and_a_perturbed_gain_is_seen() {
    use host_sim::trace_rrp::{self, format};
    let mut rec = trace_rrp::record(300).expect("record");
    let bytes = rec.encode();
    let t = format::Trace::parse(&bytes).expect("parse");
    assert_eq!(*t.header(), rec.header);
    let ticks: Vec<_> = t.ticks().collect::<Result<_, _>>().expect("ticks");
    assert!(ticks == rec.ticks);
    rec.header.cfg.kp_track = f32::from_bits(rec.header.cfg.kp_track.to_bits() + 1);
    assert!(rec.first_torque_mismatch().expect("replay").is_some());
}

/// The committed RRP trace holds the rows the recorder uses now.
#[test]
fn committed_rrp_trace_has_the_recorders_rows() {
    use host_sim::trace_rrp::{self, format};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(trace_rrp::DEFAULT_PATH);
    let bytes = std::fs::read(&path).expect("committed RRP trace");
    let t = format::Trace::parse(&bytes).expect("parse");
    let fresh = trace_rrp::record(10).expect("record");
    let (h, f) = (t.header(), &fresh.header);
    assert_eq!(h.ticks, trace_rrp::DEFAULT_TICKS);
    assert_eq!((h.cfg, h.params), (f.cfg, f.params));
}
