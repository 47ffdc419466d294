//! Sensor models: quantisation bound, noise statistics and bias, delay, composition, and the
//! description helpers (TOML keys, perturb/scale).
use host_sim::plant::robots::{
    link, perturb, rp, rrp, scale, LinkDescription, RpDescription, RrpDescription,
};
use host_sim::sensors::{Channels, Delay, Ideal, Noise, Quantizer, Stage};
use nalgebra::Vector2;

#[test]
fn quantizer_error_is_at_most_half_a_count() {
    let mut enc = Quantizer::per_rev(1000.0).unwrap();
    let step = std::f64::consts::TAU / 1000.0;
    let mut distinct = std::collections::BTreeSet::new();
    for k in 0..10_000 {
        let x = -3.0 + 6.0 * k as f64 / 10_000.0;
        let y = enc.apply(x);
        assert!((y - x).abs() <= 0.5 * step + 1e-15);
        // The output is an integer number of counts.
        let counts = y / step;
        assert!((counts - counts.round()).abs() < 1e-9);
        distinct.insert(counts.round() as i64);
    }
    // 6 rad of travel at 1000 counts/rev.
    assert!((distinct.len() as f64 - 6.0 / step).abs() <= 2.0);
    let mut lin = Quantizer::per_metre(1e4).unwrap();
    assert!((lin.apply(0.123_456) - 0.1235).abs() < 1e-12);
    assert!(Quantizer::new(0.0).is_err() && Quantizer::per_rev(f64::NAN).is_err());
}

#[test]
fn noise_has_the_requested_mean_and_sigma_and_is_reproducible() {
    let (sigma, bias) = (0.3, -0.1);
    let mut a = Noise::new(sigma, bias, 42).unwrap();
    let mut b = Noise::new(sigma, bias, 42).unwrap();
    let mut other = Noise::new(sigma, bias, 43).unwrap();
    let n = 200_000;
    let (mut sum, mut sum2, mut same, mut differs) = (0.0, 0.0, true, false);
    for _ in 0..n {
        let e = a.apply(1.0) - 1.0;
        same &= b.apply(1.0) - 1.0 == e;
        differs |= other.apply(1.0) - 1.0 != e;
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / n as f64;
    let sd = (sum2 / n as f64 - mean * mean).sqrt();
    // Standard errors: sigma / sqrt(n) ~ 7e-4 for the mean, ~ 5e-4 for sigma.
    assert!((mean - bias).abs() < 4e-3, "mean {mean}");
    assert!((sd - sigma).abs() < 3e-3, "sd {sd}");
    assert!(same && differs);
    assert!(Noise::new(-1.0, 0.0, 1).is_err() && Noise::new(0.1, f64::NAN, 1).is_err());
}

#[test]
fn delay_shifts_by_k_samples_and_composes() {
    let mut d = Delay::<3>::new(-1.0);
    let out: Vec<f64> = (0..6).map(|k| d.apply(k as f64)).collect();
    assert_eq!(out, vec![-1.0, -1.0, -1.0, 0.0, 1.0, 2.0]);
    let mut none = Delay::<0>::new(5.0);
    assert_eq!(none.apply(2.5), 2.5);
    // Quantise then delay by one sample.
    let mut s = Quantizer::new(0.5)
        .unwrap()
        .then(Delay::<1>::new(0.0))
        .then(Ideal);
    assert_eq!(s.apply(1.3), 0.0);
    assert_eq!(s.apply(2.2), 1.5);
    assert_eq!(s.apply(0.0), 2.0);
    // One encoder per joint: rotary on q1, linear on q2.
    let mut enc = Channels([
        Quantizer::per_rev(4096.0).unwrap(),
        Quantizer::per_metre(1e5).unwrap(),
    ]);
    let y = enc.apply(&Vector2::new(0.1, 0.123_456_7));
    assert!((y[0] - 0.1).abs() <= std::f64::consts::PI / 4096.0);
    assert!((y[1] - 0.12346).abs() < 1e-12);
}

#[test]
fn descriptions_read_the_seed_keys_from_toml() {
    let d: RrpDescription = toml::from_str("L = 0.7\nm1 = 9.0\nIc2 = 0.08\ng0 = 9.8").unwrap();
    assert_eq!((d.l, d.m1, d.ic2, d.g0), (0.7, 9.0, 0.08, 9.8));
    assert_eq!(d.m2, RrpDescription::default().m2);
    let r: RpDescription =
        toml::from_str("I1 = 0.6\nI2 = 0.2\nm2 = 3.0\nd = 0.1\nL = 1.5").unwrap();
    assert_eq!((r.i1, r.i2, r.m2, r.d, r.l), (0.6, 0.2, 3.0, 0.1, 1.5));
    let l: LinkDescription = toml::from_str("I = 0.9\nm_p = 1.0\nI_p = 0.02\ng0 = 0.0").unwrap();
    assert_eq!((l.i, l.m_p, l.i_p, l.g0), (0.9, 1.0, 0.02, 0.0));
    assert!(rrp(&d).is_ok() && rp(&r).is_ok() && link(&l).is_ok());
}

#[test]
fn perturb_and_scale_change_the_plant() {
    let d = RrpDescription::default();
    let heavier = scale(&d, &[("m3", 1.2), ("Ic1", 0.5)]).unwrap();
    assert!((heavier.m3 - 1.2).abs() < 1e-15 && (heavier.ic1 - 0.15).abs() < 1e-15);
    assert_eq!(heavier.m2, d.m2);
    assert!(scale(&d, &[("nope", 2.0)]).is_err());
    let p = perturb(&d, |k, v| if k == "g0" { 0.0 } else { v });
    assert_eq!(p.g0, 0.0);
    let q = nalgebra::Vector3::new(0.2, 0.3, 0.5);
    let (a, b) = (rrp(&d).unwrap(), rrp(&heavier).unwrap());
    let (ma, mb) = (
        a.at(&q).unwrap().mass_matrix(),
        b.at(&q).unwrap().mass_matrix(),
    );
    assert!((ma[(2, 2)] - 1.0).abs() < 1e-12 && (mb[(2, 2)] - 1.2).abs() < 1e-12);
}
