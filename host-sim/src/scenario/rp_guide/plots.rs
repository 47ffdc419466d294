//! The plots of an RP-guide run (`--out`): each actual trace next to its reference.
use super::{RpGuideConfig, Source};
use crate::output::PlotSpec;

/// The plots written by `--out` for a run of `cfg`: u with u_d; lambda with lambda_d (and the
/// sensor's lambda_meas when the sensor is the lambda source); |e_u|, |e_lambda| on log axes;
/// the joint efforts; h(q).
pub fn plots(cfg: &RpGuideConfig) -> Vec<PlotSpec> {
    let title = "normal force lambda (plant) and its set-point";
    // the sensor's noisy reading first, the plant's lambda drawn over it
    let lambda = match cfg.source {
        Source::Sensor => PlotSpec::over_time(
            "lambda.png",
            title,
            &["lambda_meas", "lambda"],
            "lambda [N]",
        )
        .labels(&["lambda_meas (sensor)", "lambda (plant)"])
        .reference("lambda_d", cfg.lambda_d, 1),
        Source::Model => PlotSpec::over_time("lambda.png", title, &["lambda"], "lambda [N]")
            .labels(&["lambda (plant)"])
            .reference("lambda_d", cfg.lambda_d, 0),
    };
    vec![
        PlotSpec::over_time(
            "u.png",
            "tangent velocity u and its set-point",
            &["u"],
            "u [m/s]",
        )
        .labels(&["u (plant)"])
        .reference("u_d", cfg.u_d, 0),
        lambda,
        PlotSpec::over_time(
            "e_u.png",
            "velocity error e_u = u_d - u",
            &["e_u"],
            "e_u [m/s]",
        )
        .labels(&["|e_u|"])
        .log_abs(),
        PlotSpec::over_time(
            "e_lambda.png",
            "force error e_lambda = lambda_d - lambda",
            &["e_lambda"],
            "e_lambda [N]",
        )
        .labels(&["|e_lambda|"])
        .log_abs(),
        PlotSpec::over_time(
            "tau.png",
            "joint efforts",
            &["tau1", "tau2"],
            "tau1 [N m], tau2 [N]",
        )
        .labels(&["tau1 [N m]", "tau2 [N]"]),
        PlotSpec::over_time(
            "h.png",
            "constraint h(q) = x + y - L (plant)",
            &["h"],
            "h [m]",
        ),
    ]
}
