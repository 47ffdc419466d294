//! The few numeric kernels the MCU needs fast, in single precision only.
//!
//! On the Cortex-M4F, `f64` is software-emulated: libm's `sinf` (which works in `f64` inside) costs
//! about 1,200 instructions. [`sin_cos`] stays in `f32` and costs a few dozen FPU instructions.

/// Parts of pi/2 for the Cody-Waite reduction `r = x - k pi/2`.
///
/// `PIO2_1..3` each carry 11 significant bits, so `k * PIO2_i` is exact for |k| < 2^13
/// (|x| <= ~12,800 rad); `PIO2_4` is the rest of pi/2 rounded to `f32`. Together they hold pi/2 to
/// about 2^-65 relative. A split in three parts (11 + 11 + 24 bits) leaves a residual of 1.7e-15
/// times k: measured, up to 974 ulp at the floats next to multiples of pi/2 below 1e4 (the closest
/// one, x = 252.8982, has |r| = 4.2e-9); the fourth part costs one multiply-subtract and brings
/// the worst case down to 1.6 ulp.
const PIO2_1: f32 = 1.5703125;
const PIO2_2: f32 = 4.837513e-4;
const PIO2_3: f32 = 7.5495336e-8;
const PIO2_4: f32 = 2.563344e-12;

/// 2^23 + [`K_OFFSET`]: adding it to an `f32` y with -K_OFFSET - 1/2 <= y < 2^23 - K_OFFSET
/// rounds y to the nearest integer k (ties to even, the spacing of the floats in [2^23, 2^24)
/// is 1), as the float 2^23 + K_OFFSET + k, whose bits are [`TWO_23_BITS`] + K_OFFSET + k:
/// the quadrant and the range check read k from those bits (no float-to-integer conversion);
/// subtracting it again gives k as a float. For every k the kernels accept, the same rounding
/// as adding and subtracting 1.5 * 2^23 (the same binade).
#[allow(clippy::cast_precision_loss)] // 4096: exact
const ROUND_MAGIC: f32 = 8_388_608.0 + K_OFFSET as f32;

/// The bits of 2^23 (`f32`).
const TWO_23_BITS: u32 = 0x4B00_0000;

/// The k = round(2x/pi) that the kernels accept: -K_OFFSET <= k < K_SPAN - K_OFFSET (-4096 to
/// 4095), i.e. K_OFFSET + k < K_SPAN, a test of the bits of t = k + [`ROUND_MAGIC`] above the
/// low 13 (the compiler's mask, compare and branch). K_OFFSET is a multiple of 4: the low bits
/// of K_OFFSET + k are those of k, the quadrant. Within the range the reduction's products
/// h PIO2_1..3 are exact (checked for every h = k and k - 1/2 with |h| <= 4096.5).
const K_OFFSET: u32 = 4096;
const K_SPAN: u32 = 8192;
const _: () = assert!(K_OFFSET.is_multiple_of(4) && K_OFFSET < K_SPAN);

/// Minimax coefficients of sin r = r + r^3 (S1 + r^2 (S2 + r^2 S3)) on [-pi/4, pi/4]
/// (Cephes `sinf`, relative error < 1 ulp in single precision).
const S1: f32 = -0.16666655;
const S2: f32 = 0.008332161;
const S3: f32 = -1.9515296e-4;

/// Minimax coefficients of cos r = 1 - r^2/2 + r^4 (C1 + r^2 (C2 + r^2 C3)) on [-pi/4, pi/4]
/// (Cephes `cosf`).
const C1: f32 = 0.041666646;
const C2: f32 = -0.0013887316;
const C3: f32 = 2.4433157e-5;

/// Largest |x| (rad) that [`sin_cos`] and [`sigma_delta`] accept: within it the reduction is
/// exact (see the constants) and the results are accurate to a few ulp.
///
/// Beyond it (at the latest 6 rad beyond it: k = round(2x/pi) beyond -4096..=4095) both return
/// `(NaN, NaN)` rather than a silently
/// wrong value (a 3-part reduction
/// would lose k * 1.7e-15 rad, e.g. 3e-9 at 1e6 rad, and the f32 input itself is then only known
/// to 0.06 rad): the models refuse such an angle with [`crate::error::ModelError::AngleOutOfRange`]
/// and the controllers fault. A joint that turned more than 1 023 revolutions is unwound by the
/// caller, not by the kernel.
pub const ANGLE_MAX: f32 = 6.43e3;

/// Sine and cosine of one angle `x` (rad), single precision, as `(sin x, cos x)`.
///
/// Cody-Waite reduction by pi/2 (`k = round(2x/pi)`, four-part split of pi/2, see the constants)
/// and minimax polynomials on [-pi/4, pi/4]; the quadrant `k mod 4` swaps and negates the two
/// polynomials without branches. Accuracy (measured against `f64` sin/cos in the host test
/// `math::tests`): a few ulp of the result for |x| <= [`ANGLE_MAX`], including the floats
/// closest to multiples of pi/2. A non-finite `x`, or |x| > [`ANGLE_MAX`] + 6, gives
/// `(NaN, NaN)`.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    // k = nearest integer to x * 2/pi (NaN/inf propagate into r, and fail the range check).
    let t = x * core::f32::consts::FRAC_2_PI + ROUND_MAGIC;
    let kf = t - ROUND_MAGIC;
    let r = (((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3) - kf * PIO2_4;
    kernel(r, t.to_bits(), 1.0)
}

/// `(sin x + cos x, cos x - sin x)` for `x` in rad, computed as
/// `sqrt(2) (sin(x + pi/4), cos(x + pi/4))` with the shift by pi/4 done inside the exact
/// reduction: r = x - (2k - 1) pi/4 with the four parts of pi/4 (halves of those of pi/2, so the
/// products stay exact for |2k - 1| < 2^13, i.e. |x| <= [`ANGLE_MAX`]), and sqrt(2) folded into
/// the polynomials.
///
/// Why: the sum `s + c` of two rounded values, or `x + pi/4` rounded before the reduction, loses
/// up to ulp(1) = 1.2e-7 absolute where the result vanishes (at x = -pi/4 and 3 pi/4: the ends of
/// the guide x + y = L of seed Ex. 3); this keeps a few ulp of relative accuracy there. Same
/// polynomials and quadrant logic as [`sin_cos`]; `(NaN, NaN)` as for [`sin_cos`].
#[inline]
pub fn sigma_delta(x: f32) -> (f32, f32) {
    // x + pi/4 = r + k pi/2, k = round(2x/pi + 1/2)
    let t = (x * core::f32::consts::FRAC_2_PI + 0.5) + ROUND_MAGIC;
    let kf = t - ROUND_MAGIC;
    // h = k - 1/2 (exact): h PIO2_i = (2k - 1) (PIO2_i / 2), the same exact products as with the
    // halves of the parts, one subtraction.
    let h = kf - 0.5;
    let r = (((x - h * PIO2_1) - h * PIO2_2) - h * PIO2_3) - h * PIO2_4;
    kernel(r, t.to_bits(), core::f32::consts::SQRT_2)
}

/// `scale` (sin(r + k pi/2), cos(r + k pi/2)) for a reduced |r| <= pi/4 (the kernel of
/// [`sin_cos`], scale 1, and [`sigma_delta`], scale sqrt(2): the scale enters the polynomials'
/// constants, one multiply); `t_bits` are the bits of k + [`ROUND_MAGIC`]; `(NaN, NaN)` when k
/// is outside the range of [`K_OFFSET`] (or `x` is not finite).
#[inline(always)]
fn kernel(r: f32, t_bits: u32, scale: f32) -> (f32, f32) {
    let z = r * r;
    let rs = scale * r;
    let sin_r = rs + rs * z * (S1 + z * (S2 + z * S3));
    let cos_r =
        scale - (0.5 * scale) * z + z * z * (scale * C1 + z * (scale * C2 + z * (scale * C3)));
    // Quadrant: sin(r + k pi/2), cos(r + k pi/2), from K_OFFSET + k (the same low bits as k).
    // k outside the kernels' range (a NaN or infinite x included: its bits are far from
    // 2^23's): NaN, out of line. One integer compare on the quadrant the kernel needs anyway.
    let quadrant = t_bits.wrapping_sub(TWO_23_BITS);
    if quadrant >= K_SPAN {
        return out_of_range();
    }
    // sin(r + k pi/2), cos(r + k pi/2): both negated for quadrants 2, 3, then (cos, -sin) for
    // odd quadrants (a negation is exact: the same bits as flipping the sign bit).
    let (a, b) = if quadrant & 1 != 0 {
        (cos_r, -sin_r)
    } else {
        (sin_r, cos_r)
    };
    if quadrant & 2 != 0 {
        (-a, -b)
    } else {
        (a, b)
    }
}

/// The result for an angle beyond [`ANGLE_MAX`]: `(NaN, NaN)` (see [`sin_cos`]).
#[cold]
#[inline(never)]
fn out_of_range() -> (f32, f32) {
    (f32::NAN, f32::NAN)
}

/// `x` clamped into [-max, max] for a `max` >= 0; NaN stays NaN (as `f32::clamp`).
///
/// By comparisons: `f32::clamp` asserts `min <= max`, which links a panic with float formatting
/// (~20 KiB) into the image, and `f32::min`/`max` are libm calls on the Cortex-M4F.
#[inline]
pub fn clamp_abs(x: f32, max: f32) -> f32 {
    if x > max {
        max
    } else if x < -max {
        -max
    } else {
        x
    }
}

/// The eigenvalues of the symmetric 3x3 matrix `a` (its upper triangle is read), in no
/// particular order: cyclic Jacobi rotations, each zeroing one off-diagonal entry, until the
/// off-diagonal part is below the f32 rounding of the diagonal (quadratic convergence: a few
/// sweeps), at most [`JACOBI_SWEEPS`]. `None` for a non-finite entry, or one that becomes
/// non-finite (overflow).
///
/// Instead of nalgebra's `SymmetricEigen` (Householder tridiagonalisation and implicit QR,
/// ~2.9 KB of the board's flash for one 3x3 use) where only the eigenvalues are needed: a few
/// hundred bytes. Accurate to a few ulp of the largest eigenvalue (each rotation is
/// orthogonal to the rounding), checked against nalgebra in the tests.
pub fn sym3_eigenvalues(a: &nalgebra::Matrix3<f32>) -> Option<[f32; 3]> {
    let (mut d0, mut d1, mut d2) = (a.m11, a.m22, a.m33);
    let (mut o01, mut o02, mut o12) = (a.m12, a.m13, a.m23);
    for _ in 0..JACOBI_SWEEPS {
        let off = o01.abs() + o02.abs() + o12.abs();
        let scale = d0.abs() + d1.abs() + d2.abs();
        if !(off.is_finite() && scale.is_finite()) {
            return None;
        }
        if off <= 0.25 * f32::EPSILON * scale {
            break;
        }
        // the planes (0, 1), (0, 2), (1, 2): rotate(a_pp, a_qq, a_pq, a_rp, a_rq), r the third
        (d0, d1, o02, o12) = rotate(d0, d1, o01, o02, o12);
        o01 = 0.0;
        (d0, d2, o01, o12) = rotate(d0, d2, o02, o01, o12);
        o02 = 0.0;
        (d1, d2, o01, o02) = rotate(d1, d2, o12, o01, o02);
        o12 = 0.0;
    }
    let d = [d0, d1, d2];
    d.iter().all(|x| x.is_finite()).then_some(d)
}

/// One Jacobi rotation J of the plane (p, q) with J^T A J zeroing a_pq: the new
/// (a_pp, a_qq, a_rp, a_rq) of the symmetric 3x3 A (r the third index). The tangent
/// t = sgn(theta) / (|theta| + sqrt(theta^2 + 1)), theta = (a_qq - a_pp) / (2 a_pq), is the
/// smaller root of t^2 + 2 theta t - 1 = 0 (the rotation by at most pi/4; Golub & Van Loan,
/// Matrix Computations, Alg. 8.5.1); beyond |theta| = 1e18 (theta^2 would overflow) t = 1 / (2 theta).
fn rotate(app: f32, aqq: f32, apq: f32, arp: f32, arq: f32) -> (f32, f32, f32, f32) {
    if apq == 0.0 {
        return (app, aqq, arp, arq);
    }
    let theta = (aqq - app) / (2.0 * apq);
    let t = if theta.abs() > 1.0e18 {
        0.5 / theta
    } else {
        let t = 1.0 / (theta.abs() + libm::sqrtf(theta * theta + 1.0));
        if theta < 0.0 {
            -t
        } else {
            t
        }
    };
    let c = 1.0 / libm::sqrtf(t * t + 1.0);
    let s = t * c;
    (
        app - t * apq,
        aqq + t * apq,
        c * arp - s * arq,
        s * arp + c * arq,
    )
}

/// Most sweeps of [`sym3_eigenvalues`] (its convergence is quadratic: 4-6 are enough for
/// any finite matrix in f32).
pub const JACOBI_SWEEPS: usize = 12;

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// Error of `approx` against the exact `f64` value, in ulp of the exact value (as `f32`),
    /// with the ulp floored at that of 2^-126 (subnormal results are not graded).
    fn ulp_err(approx: f32, exact: f64) -> f64 {
        let e = exact as f32;
        let mag = e.abs().max(f32::MIN_POSITIVE);
        let ulp = (f32::from_bits(mag.to_bits() + 1) - mag) as f64;
        (approx as f64 - exact).abs() / ulp
    }

    fn worst(xs: &[f32]) -> (f64, f32) {
        worst_of(xs, sin_cos, 0.0)
    }

    /// (sin, cos)(x + j pi/4) in f64, with the shift inside an f64 reduction by pi/4 (fused
    /// multiply-add and a two-part pi/4), so that the reference keeps its relative accuracy where
    /// the result vanishes (x + pi/4 rounded in f64 would not).
    fn reference(x: f32, j: f64) -> (f64, f64) {
        const PI4_LO: f64 = 3.061_616_997_868_383e-17;
        let x = x as f64;
        let m = ((x / core::f64::consts::FRAC_PI_4 + j) / 2.0).round() * 2.0 - j;
        let r = (-m).mul_add(core::f64::consts::FRAC_PI_4, x) - m * PI4_LO;
        let (s, c) = r.sin_cos();
        // x + j pi/4 = r + (m + j) pi/4, and (m + j) / 2 is an integer
        match (((m + j) / 2.0) as i64).rem_euclid(4) {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        }
    }

    /// Worst ulp error of `f(x)` against (sin, cos)(x + j pi/4) in f64.
    fn worst_of(xs: &[f32], f: fn(f32) -> (f32, f32), j: f64) -> (f64, f32) {
        let mut w = (0.0, 0.0);
        for &x in xs {
            let (s, c) = f(x);
            let (rs, rc) = reference(x, j);
            let e = ulp_err(s, rs).max(ulp_err(c, rc));
            if e > w.0 {
                w = (e, x);
            }
        }
        w
    }

    /// Floats next to every multiple of pi/2 up to 1e4 (where sin or cos is tiny and a weak
    /// reduction shows), their neighbours, and multiples of pi/4 (quadrant boundaries).
    fn edge_points() -> Vec<f32> {
        let mut v = Vec::new();
        for k in -7700i32..=7700 {
            for frac in [0.0f64, 0.5, -0.5] {
                let x = (k as f64 + frac) * core::f64::consts::FRAC_PI_2;
                if x.abs() > ANGLE_MAX as f64 {
                    continue;
                }
                let f = x as f32;
                v.push(f);
                v.push(f32::from_bits(f.to_bits() + 1));
                if f != 0.0 {
                    v.push(f32::from_bits(f.to_bits() - 1));
                }
            }
        }
        v.extend_from_slice(&[
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            1e-30,
            -1e-20,
            1e-8,
            0.1,
            1.0,
            -1.0,
            3.0,
            ANGLE_MAX,
            -ANGLE_MAX,
        ]);
        v
    }

    /// Deterministic pseudo-random points, log-uniform in magnitude and uniform in sign.
    fn random_points(n: usize) -> Vec<f32> {
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                let sign = if state & 1 == 0 { 1.0 } else { -1.0 };
                let mag = if state & 2 == 0 {
                    u * 7.0 // the usual joint range, dense
                } else {
                    10f64.powf(-6.0 + 9.7 * u) // 1e-6 .. 5e3
                };
                (sign * mag) as f32
            })
            .collect()
    }

    #[test]
    fn accurate_to_a_few_ulp_on_edge_points() {
        let (e, x) = worst(&edge_points());
        std::println!("edge points: worst {e:.2} ulp at x = {x:e}");
        assert!(e <= 3.0, "{e} ulp at x = {x}");
    }

    #[test]
    fn accurate_to_a_few_ulp_on_random_points() {
        let (e, x) = worst(&random_points(400_000));
        std::println!("random points: worst {e:.2} ulp at x = {x:e}");
        assert!(e <= 3.0, "{e} ulp at x = {x}");
    }

    #[test]
    fn exact_values_and_symmetry() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(-0.0);
        assert!(s == 0.0 && c == 1.0);
        for &x in &[0.3f32, 1.2, 2.5, 100.0, 5999.0] {
            let (s, c) = sin_cos(x);
            let (sn, cn) = sin_cos(-x);
            assert_eq!(sn, -s);
            assert_eq!(cn, c);
        }
    }

    #[test]
    fn non_finite_gives_nan_pair() {
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "x = {x}");
        }
    }

    #[test]
    fn shifted_by_pi_4_is_accurate_where_sigma_and_delta_vanish() {
        // edge_points holds the floats next to every odd multiple of pi/4, where one of
        // sin(x + pi/4), cos(x + pi/4) vanishes: relative accuracy there is the point.
        let pts: Vec<f32> = edge_points()
            .into_iter()
            .chain(random_points(200_000))
            .filter(|x| x.abs() <= ANGLE_MAX)
            .collect();
        let sd = |x: f32| {
            let (s, d) = sigma_delta(x);
            // back to sin(x + pi/4), cos(x + pi/4) in f64 (exact scaling, error of sqrt(2) 1e-16)
            let k = core::f64::consts::FRAC_1_SQRT_2;
            ((s as f64 * k) as f32, (d as f64 * k) as f32)
        };
        let (e, x) = worst_of(&pts, sd, 1.0);
        std::println!("sigma_delta: worst {e:.2} ulp at x = {x:e}");
        assert!(e <= 3.0, "{e} ulp at x = {x}");
        // The naive forms lose this: s + c at the float next to -pi/4.
        let x = -core::f32::consts::FRAC_PI_4;
        let (s, c) = sin_cos(x);
        let exact = core::f64::consts::SQRT_2 * reference(x, 1.0).0;
        let (sigma, _) = sigma_delta(x);
        let good = (sigma as f64 - exact).abs() / exact.abs();
        let naive = ((s + c) as f64 - exact).abs() / exact.abs();
        std::println!("sigma at q1 = {x:e}: shifted {good:.1e}, s + c {naive:.1e}");
        assert!(good < 1e-6 && naive > 1e-2);
    }

    #[test]
    fn beyond_the_range_gives_nan_never_a_wrong_value() {
        for x in [
            ANGLE_MAX + 6.0,
            -ANGLE_MAX - 6.0,
            -7.0e3,
            1e6,
            -3e7,
            1e20,
            f32::MAX,
            -f32::MAX,
        ] {
            for (s, c) in [sin_cos(x), sigma_delta(x)] {
                assert!(s.is_nan() && c.is_nan(), "x = {x}: {s} {c}");
            }
        }
        for x in [ANGLE_MAX, -ANGLE_MAX] {
            let (s, c) = sin_cos(x);
            assert!((s as f64 - (x as f64).sin()).abs() < 3e-7);
            assert!((c as f64 - (x as f64).cos()).abs() < 3e-7);
        }
    }

    /// The f64 eigenvalues (nalgebra's symmetric QR, an independent algorithm), ascending.
    fn reference_eigenvalues(a: &nalgebra::Matrix3<f32>) -> [f64; 3] {
        let mut ev: [f64; 3] = nalgebra::SymmetricEigen::new(a.cast::<f64>())
            .eigenvalues
            .into();
        ev.sort_by(f64::total_cmp);
        ev
    }

    fn sorted(mut e: [f32; 3]) -> [f32; 3] {
        e.sort_by(f32::total_cmp);
        e
    }

    /// Q diag(l) Q^T in f32 for a rotation from three angles.
    fn with_spectrum(l: [f32; 3], angles: [f32; 3]) -> nalgebra::Matrix3<f32> {
        let r = nalgebra::Rotation3::from_euler_angles(angles[0], angles[1], angles[2]);
        let q = r.matrix();
        q * nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::from(l)) * q.transpose()
    }

    /// Against the f64 reference on 20 000 seeded random symmetric matrices: dense entries,
    /// and given spectra over 12 decades (the covariances of the identification: spread,
    /// repeated and zero eigenvalues), within a few ulp of the largest |eigenvalue|.
    #[test]
    fn sym3_eigenvalues_match_the_f64_symmetric_qr() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut worst = 0.0_f64;
        for case in 0..20_000 {
            let a = if case % 2 == 0 {
                let mut a = nalgebra::Matrix3::<f32>::zeros();
                for i in 0..3 {
                    for j in i..3 {
                        let x =
                            rng.random_range(-1.0..1.0_f32) * 10f32.powi(rng.random_range(-3..4));
                        a[(i, j)] = x;
                        a[(j, i)] = x;
                    }
                }
                a
            } else {
                let mut l = [0.0_f32; 3];
                for x in &mut l {
                    *x = match rng.random_range(0..4) {
                        0 => 0.0,
                        1 => 1.0,
                        _ => 10f32.powf(rng.random_range(-6.0..6.0)),
                    };
                }
                let ang = [
                    rng.random_range(-3.2..3.2),
                    rng.random_range(-1.5..1.5),
                    rng.random_range(-3.2..3.2),
                ];
                with_spectrum(l, ang)
            };
            let got = sorted(sym3_eigenvalues(&a).expect("finite matrix"));
            let exact = reference_eigenvalues(&a);
            let big = exact
                .iter()
                .fold(0.0_f64, |m, x| m.max(x.abs()))
                .max(f64::MIN_POSITIVE);
            for (g, e) in got.iter().zip(exact) {
                worst = worst.max((f64::from(*g) - e).abs() / big);
            }
        }
        assert!(
            worst < 4.0 * f64::from(f32::EPSILON),
            "worst error {worst} of the largest"
        );
    }

    /// Exact cases: a diagonal matrix as it is, a zero matrix, a 2x2 block's closed form,
    /// and the refusals of a non-finite or overflowing input.
    #[test]
    fn sym3_eigenvalues_edges() {
        let d = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, -1.0, 2.0));
        assert_eq!(sym3_eigenvalues(&d), Some([3.0, -1.0, 2.0]));
        assert_eq!(
            sym3_eigenvalues(&nalgebra::Matrix3::zeros()),
            Some([0.0; 3])
        );
        // [[2, 1], [1, 2]] (+) [5]: 1, 3, 5
        let b = nalgebra::Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0);
        let e = sorted(sym3_eigenvalues(&b).expect("finite"));
        for (g, x) in e.iter().zip([1.0_f32, 3.0, 5.0]) {
            assert!((g - x).abs() <= 2.0 * f32::EPSILON * 5.0, "{e:?}");
        }
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut a = b;
            a[(0, 2)] = bad;
            a[(2, 0)] = bad;
            assert_eq!(sym3_eigenvalues(&a), None, "{bad}");
            let mut a = b;
            a[(1, 1)] = bad;
            assert_eq!(sym3_eigenvalues(&a), None, "{bad}");
        }
        // entries near f32::MAX: the sums overflow, refused rather than a wrong spectrum
        let huge = nalgebra::Matrix3::from_element(3.0e38_f32);
        assert_eq!(sym3_eigenvalues(&huge), None);
    }
}
