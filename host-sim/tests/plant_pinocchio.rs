//! The generic plant against Pinocchio's reference vectors (tests/reference/*.json, produced by
//! Pinocchio's own algorithms from the robots' geometry; see tests/reference/README.md).
use host_sim::plant::robots::{rp, rp_guide, rrp, RpDescription, RrpDescription};
use host_sim::plant::{forward_dynamics, Constraint};
use nalgebra::{SVector, Vector2, Vector3};
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/../tests/reference/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn vec<const N: usize>(v: &Value) -> SVector<f64, N> {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), N);
    SVector::from_fn(|i, _| a[i].as_f64().unwrap())
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * (1.0 + want.abs()),
        "{what}: got {got}, want {want}"
    );
}

#[test]
fn rrp_matches_pinocchio() {
    let data = load("rrp_pinocchio.json");
    let cases = data["cases"].as_array().unwrap();
    let cli = data["cli_cases"].as_array().unwrap();
    assert!(cases.len() >= 50);
    for case in cases.iter().chain(cli) {
        // The description deserializes from the seed's keys; I_off is not in the file.
        let d: RrpDescription = serde_json::from_value(case["params"].clone()).unwrap();
        let chain = rrp(&d).unwrap();
        let q: Vector3<f64> = vec(&case["q"]);
        let qd: Vector3<f64> = vec(&case["qd"]);
        let pose = chain.at(&q).unwrap();
        let m = pose.mass_matrix();
        for r in 0..3 {
            let row: Vector3<f64> = vec(&case["M"][r]);
            for c in 0..3 {
                close("M", m[(r, c)], row[c], 1e-10);
            }
        }
        let g = pose.gravity_torque();
        let c = pose.bias(&qd) - g;
        let g_ref: Vector3<f64> = vec(&case["g"]);
        let c_ref: Vector3<f64> = vec(&case["c"]);
        for i in 0..3 {
            close("g", g[i], g_ref[i], 1e-10);
            close("c", c[i], c_ref[i], 1e-10);
        }
        close(
            "U",
            pose.potential_energy(),
            case["U"].as_f64().unwrap(),
            1e-10,
        );
        let p = pose.tool_position();
        let p_ref: Vector2<f64> = vec(&case["p"]);
        close("px", p.x, p_ref.x, 1e-12);
        close("py", p.y, p_ref.y, 1e-12);
        let j = pose.tool_jacobian();
        for r in 0..2 {
            let row: Vector3<f64> = vec(&case["J"][r]);
            for k in 0..3 {
                close("J", j[(r, k)], row[k], 1e-12);
            }
        }
    }
}

#[test]
fn rp_on_guide_matches_pinocchio_kkt() {
    let data = load("rp_pinocchio.json");
    let cases = data["cases"].as_array().unwrap();
    assert!(cases.len() >= 50);
    for case in cases {
        let d: RpDescription = serde_json::from_value(case["params"].clone()).unwrap();
        let chain = rp(&d).unwrap();
        let guide: Constraint = rp_guide(&d).unwrap();
        let q: Vector2<f64> = vec(&case["q"]);
        let qd: Vector2<f64> = vec(&case["qd"]);
        let tau: Vector2<f64> = vec(&case["tau"]);
        let pose = chain.at(&q).unwrap();
        let m = pose.mass_matrix();
        for r in 0..2 {
            let row: Vector2<f64> = vec(&case["M"][r]);
            for k in 0..2 {
                close("M", m[(r, k)], row[k], 1e-10);
            }
        }
        let c = pose.bias(&qd);
        let c_ref: Vector2<f64> = vec(&case["c"]);
        let a = guide.a(&pose);
        let a_ref: Vector2<f64> = vec(&case["A"]);
        for i in 0..2 {
            close("c", c[i], c_ref[i], 1e-10);
            close("A", a[i], a_ref[i], 1e-12);
        }
        assert!(guide.h(&pose).abs() < 1e-12, "state off the guide");
        let adot = guide.adot_qd(&pose.tool_jdot_qd(&qd));
        close("Adot qd", adot, case["adot_qd"].as_f64().unwrap(), 1e-10);
        let acc = forward_dynamics(&chain, Some(&guide), &q, &qd, &tau).unwrap();
        let qdd_ref: Vector2<f64> = vec(&case["qdd"]);
        for i in 0..2 {
            close("qdd", acc.qdd[i], qdd_ref[i], 1e-9);
        }
        close(
            "lambda",
            acc.lambda.unwrap(),
            case["lambda"].as_f64().unwrap(),
            1e-9,
        );
    }
}
