//! `atan2` and `sin_cos` for the kinematics hot path.
//!
//! `atan2`: the rational approximation of Cephes' `atan` (S. L. Moshier, Cephes Math Library,
//! `atan.c`: range reduction to `|x| <= 0.66` and a 4/5 rational in `x^2`, relative error
//! about 1e-16), with the quadrant logic of `atan2`. It avoids the correctly-rounded (and
//! slower) libm `atan2`; tests compare it with `f64::atan2` to a few ulp.
//!
//! `sin_cos`: Cody-Waite reduction by `pi/2` (the three-part constant of fdlibm's
//! `__rem_pio2`) and fdlibm's `__kernel_sin` / `__kernel_cos` polynomials on `|r| <= pi/4`,
//! branch-free so that four joint angles vectorise; libm beyond `|x| > 1e5`. Tests compare
//! it with `f64::sin_cos` to 2 ulp of 1. `sin_cos4` is it for four angles at once (one range
//! check), bit for bit.
//!
//! `tanh` (the smoothed Coulomb friction): Cephes' `tanh.c` - a 2/3 rational in `x^2` for
//! `|x| <= 0.625`, `1 - 2 / (exp(2|x|) + 1)` above with Cephes' `exp.c` inline (no libm call
//! in the friction law); tests compare it with `f64::tanh` to a few ulp.
//!
//! `adjugate_det` / `det4`: the adjugate and determinant of a 4x4 matrix by the Laplace
//! expansion in 2x2 minors (the `J_x` inverse, the forward geometry's Newton step and its
//! final singularity check); tests compare them with nalgebra's inverse and determinant.

// The polynomial and reduction constants are quoted with the digits of their sources (fdlibm,
// Cephes), more than an f64 holds.
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use nalgebra::Matrix4;

const P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136_2e2,
    -6.485_021_904_942_025e1,
];
const Q: [f64; 5] = [
    2.485_846_490_142_306_3e1,
    1.650_270_098_316_988_5e2,
    4.328_810_604_912_902_7e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];
const MOREBITS: f64 = 6.123_233_995_736_766e-17;
const T3P8: f64 = 2.414_213_562_373_095;

/// `atan(x)` for `x >= 0`.
#[inline(always)]
fn atan_pos(x: f64) -> f64 {
    let (y0, x, more) = if x > T3P8 {
        (FRAC_PI_2, -1.0 / x, MOREBITS)
    } else if x > 0.66 {
        (FRAC_PI_4, (x - 1.0) / (x + 1.0), 0.5 * MOREBITS)
    } else {
        (0.0, x, 0.0)
    };
    let z = x * x;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    y0 + (x * (z * p / q) + x + more)
}

/// Four-quadrant arctangent of `y / x` in `[-pi, pi]`, as `f64::atan2` (0 for `(0, 0)`).
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    if ax == 0.0 && ay == 0.0 {
        return if x.is_sign_negative() {
            PI.copysign(y)
        } else {
            0.0f64.copysign(y)
        };
    }
    // atan(ay / ax) in [0, pi/2] without dividing by zero.
    let a = if ay <= ax {
        atan_pos(ay / ax)
    } else {
        FRAC_PI_2 - atan_pos(ax / ay)
    };
    let a = if x < 0.0 || (x == 0.0 && x.is_sign_negative()) {
        PI - a
    } else {
        a
    };
    a.copysign(y)
}

/// `pi/2` in three parts (fdlibm `__rem_pio2`: `PIO2_1` has 33 significant bits, so
/// `n * PIO2_1` is exact for the `|n| < 2^20` used here).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_6e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_631_5e-21;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// `sin r`, `cos r` of `x = r + n pi/2` (`|r| <= pi/4`) and the quadrant `n mod 4`, for
/// `|x| <= 1e5`: Cody-Waite reduction and fdlibm's kernels.
#[inline(always)]
fn reduced_sin_cos(x: f64) -> (f64, f64, u64) {
    let k = x * std::f64::consts::FRAC_2_PI + ROUNDER;
    let quadrant = k.to_bits() & 3;
    let n = k - ROUNDER;
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = r * r;
    // fdlibm __kernel_sin / __kernel_cos (tails of the reduction ignored: |r| error ~1e-27).
    let sp = 8.333_333_333_322_489_461_24e-3
        + z * (-1.984_126_982_985_794_931_34e-4
            + z * (2.755_731_370_707_006_767_89e-6
                + z * (-2.505_076_025_340_686_341_95e-8 + z * 1.589_690_995_211_550_102_21e-10)));
    let s = r + r * z * (-1.666_666_666_666_663_243_48e-1 + z * sp);
    let cp = 4.166_666_666_666_660_190_37e-2
        + z * (-1.388_888_888_887_410_957_49e-3
            + z * (2.480_158_728_947_672_941_78e-5
                + z * (-2.755_731_435_139_066_330_35e-7
                    + z * (2.087_572_321_298_174_827_90e-9
                        + z * -1.135_964_755_778_819_482_65e-11))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * z * cp);
    (s, c, quadrant)
}

/// `(sin x, cos x)`, within 2 ulp of 1 of `f64::sin_cos` (libm for `|x| > 1e5` or non-finite).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() <= 1e5) {
        return x.sin_cos();
    }
    let (s, c, quadrant) = reduced_sin_cos(x);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// [`sin_cos`] of four angles at once, bit for bit: one range check for all four, then the
/// reduction, the polynomials and the quadrant selection branch-free in every lane (so they
/// vectorise); libm per lane if any `|x| > 1e5` or is not finite.
#[inline(always)]
pub fn sin_cos4(x: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
    if !x.iter().all(|v| v.abs() <= 1e5) {
        let mut s = [0.0; 4];
        let mut c = [0.0; 4];
        for i in 0..4 {
            (s[i], c[i]) = sin_cos(x[i]);
        }
        return (s, c);
    }
    let mut sin = [0.0; 4];
    let mut cos = [0.0; 4];
    for i in 0..4 {
        let (s, c, quadrant) = reduced_sin_cos(x[i]);
        // Quadrant q: (s, c), (c, -s), (-s, -c), (-c, s) - a swap for odd q, the sign of the
        // sine for q = 2, 3 and of the cosine for q = 1, 2 (multiplying by -1 is exact).
        let odd = quadrant & 1 == 1;
        let (a, b) = if odd { (c, s) } else { (s, c) };
        let sa = if quadrant & 2 != 0 { -1.0 } else { 1.0 };
        let sb = if (quadrant + 1) & 2 != 0 { -1.0 } else { 1.0 };
        sin[i] = a * sa;
        cos[i] = b * sb;
    }
    (sin, cos)
}

/// Cephes `exp.c`: `ln 2` in two parts (`EXP_C1` exact in a few bits) and the numerator and
/// denominator of its Pade form of `e^r`.
const EXP_C1: f64 = 6.931_457_519_531_25e-1;
const EXP_C2: f64 = 1.428_606_820_309_417_232_12e-6;
const EXP_P: [f64; 3] = [
    1.261_771_930_748_105_908_78e-4,
    3.029_944_077_074_419_613_00e-2,
    9.999_999_999_999_999_999_10e-1,
];
const EXP_Q: [f64; 4] = [
    3.001_985_051_386_644_550_42e-6,
    2.524_483_403_496_841_041_92e-3,
    2.272_655_482_081_550_287_66e-1,
    2.000_000_000_000_000_000_09,
];

/// Hyperbolic tangent, within 2 ulp of `f64::tanh` (no libm call).
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a > 0.625 {
        if a > 22.0 {
            // 1 - 2 / (e^44 + 1) rounds to 1 (also for +-inf); NaN falls through below.
            return 1.0f64.copysign(x);
        }
        // 1 - 2 / (e^2a + 1) with Cephes' exp (exp.c) inline, no libm call: 2a = n ln 2 + r,
        // |r| <= ln 2 / 2, e^r = (q + p) / (q - p) (a 2/3 Pade form), so
        // 2 / (e^2a + 1) = 2 (q - p) / (2^n (q + p) + (q - p)): one division, no cancellation.
        let x2 = 2.0 * a;
        let n = (x2 * std::f64::consts::LOG2_E + ROUNDER) - ROUNDER;
        let r = (x2 - n * EXP_C1) - n * EXP_C2;
        let rr = r * r;
        let p = r * ((EXP_P[0] * rr + EXP_P[1]) * rr + EXP_P[2]);
        let q = ((EXP_Q[0] * rr + EXP_Q[1]) * rr + EXP_Q[2]) * rr + EXP_Q[3];
        // n is in [2, 63] here: 2^n from its exponent bits.
        let two_n = f64::from_bits(((n as i64 + 1023) as u64) << 52);
        let z = 1.0 - 2.0 * (q - p) / (two_n * (q + p) + (q - p));
        return z.copysign(x);
    }
    if !(a > 0.0) {
        return x; // +-0 and NaN
    }
    let s = x * x;
    let p =
        (-9.643_991_794_250_523e-1 * s - 9.928_772_310_019_186e1) * s - 1.614_687_684_417_084_5e3;
    let q = ((s + 1.128_116_784_916_329_3e2) * s + 2.235_488_390_601_004_5e3) * s
        + 4.844_063_053_251_255e3;
    x + x * s * (p / q)
}

/// The twelve 2x2 minors of a 4x4 matrix's first two rows (`s`) and last two rows (`c`), in
/// the order of the Laplace expansion `det = s0 c5 - s1 c4 + s2 c3 + s3 c2 - s4 c1 + s5 c0`.
#[inline(always)]
fn minors(a: &Matrix4<f64>) -> ([f64; 6], [f64; 6]) {
    let m = |r: usize, c: usize| a[(r, c)];
    let s0 = m(0, 0) * m(1, 1) - m(1, 0) * m(0, 1);
    let s1 = m(0, 0) * m(1, 2) - m(1, 0) * m(0, 2);
    let s2 = m(0, 0) * m(1, 3) - m(1, 0) * m(0, 3);
    let s3 = m(0, 1) * m(1, 2) - m(1, 1) * m(0, 2);
    let s4 = m(0, 1) * m(1, 3) - m(1, 1) * m(0, 3);
    let s5 = m(0, 2) * m(1, 3) - m(1, 2) * m(0, 3);
    let c5 = m(2, 2) * m(3, 3) - m(3, 2) * m(2, 3);
    let c4 = m(2, 1) * m(3, 3) - m(3, 1) * m(2, 3);
    let c3 = m(2, 1) * m(3, 2) - m(3, 1) * m(2, 2);
    let c2 = m(2, 0) * m(3, 3) - m(3, 0) * m(2, 3);
    let c1 = m(2, 0) * m(3, 2) - m(3, 0) * m(2, 2);
    let c0 = m(2, 0) * m(3, 1) - m(3, 0) * m(2, 1);
    ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5])
}

/// Adjugate and determinant of a 4x4 matrix (`inverse = adj / det`) by the Laplace expansion
/// in the twelve 2x2 minors of its first two and last two rows: about half the products of
/// the full cofactor expansion, the determinant a by-product.
#[inline(always)]
pub fn adjugate_det(a: &Matrix4<f64>) -> (Matrix4<f64>, f64) {
    let m = |r: usize, c: usize| a[(r, c)];
    let ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5]) = minors(a);
    let det = s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0;
    #[rustfmt::skip]
    let adj = Matrix4::new(
        m(1, 1) * c5 - m(1, 2) * c4 + m(1, 3) * c3,
        -m(0, 1) * c5 + m(0, 2) * c4 - m(0, 3) * c3,
        m(3, 1) * s5 - m(3, 2) * s4 + m(3, 3) * s3,
        -m(2, 1) * s5 + m(2, 2) * s4 - m(2, 3) * s3,
        -m(1, 0) * c5 + m(1, 2) * c2 - m(1, 3) * c1,
        m(0, 0) * c5 - m(0, 2) * c2 + m(0, 3) * c1,
        -m(3, 0) * s5 + m(3, 2) * s2 - m(3, 3) * s1,
        m(2, 0) * s5 - m(2, 2) * s2 + m(2, 3) * s1,
        m(1, 0) * c4 - m(1, 1) * c2 + m(1, 3) * c0,
        -m(0, 0) * c4 + m(0, 1) * c2 - m(0, 3) * c0,
        m(3, 0) * s4 - m(3, 1) * s2 + m(3, 3) * s0,
        -m(2, 0) * s4 + m(2, 1) * s2 - m(2, 3) * s0,
        -m(1, 0) * c3 + m(1, 1) * c1 - m(1, 2) * c0,
        m(0, 0) * c3 - m(0, 1) * c1 + m(0, 2) * c0,
        -m(3, 0) * s3 + m(3, 1) * s1 - m(3, 2) * s0,
        m(2, 0) * s3 - m(2, 1) * s1 + m(2, 2) * s0,
    );
    (adj, det)
}

/// Determinant of a 4x4 matrix by the Laplace expansion in 2x2 minors of its first two and
/// last two rows (the determinant of [`adjugate_det`] without the adjugate).
#[inline]
pub fn det4(a: &Matrix4<f64>) -> f64 {
    let ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5]) = minors(a);
    s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Xorshift64 numbers uniform in [-1, 1) from `seed` (reproducible test inputs).
    fn uniform(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    #[test]
    fn matches_libm_tanh() {
        let mut next = uniform(0x1234_5678_9abc_def1u64);
        let mut worst = 0.0f64;
        for _ in 0..300_000 {
            let x = next() * 10f64.powf(3.0 * next() - 1.5);
            let (a, b) = (tanh(x), x.tanh());
            worst = worst.max((a - b).abs() / b.abs().max(1e-300));
        }
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        // The inline-exp branch on its own, densely (where the argument is 0.625 to 22).
        let mut worst = 0.0f64;
        for k in 0..=400_000 {
            let x = 0.625 + 21.375 * k as f64 / 400_000.0;
            worst = worst.max((tanh(x) - x.tanh()).abs() / x.tanh());
        }
        // 1.8 eps against glibc (itself up to 1.6 ulp from exact there; 1.4 ulp against the
        // exact value): the bound leaves room for another libm.
        assert!(
            worst <= 3.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        for x in [
            0.0,
            -0.0,
            0.625,
            -0.625,
            22.0,
            23.0,
            -40.0,
            f64::INFINITY,
            1e-300,
        ] {
            assert!(
                (tanh(x) - x.tanh()).abs() <= 2.0 * f64::EPSILON * x.tanh().abs(),
                "{x}"
            );
        }
        assert!(tanh(f64::NAN).is_nan());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn matches_libm_sin_cos() {
        let mut next = uniform(0x2545_f491_4f6c_dd1du64);
        let mut worst = 0.0f64;
        for k in 0..400_000 {
            // Joint angles (-2 pi, 2 pi), then ever larger arguments up to 1e5.
            let x = if k < 300_000 {
                next() * 2.0 * PI
            } else {
                next() * 10f64.powf(5.0 * next().abs())
            };
            let (a, b) = (sin_cos(x), x.sin_cos());
            worst = worst.max((a.0 - b.0).abs()).max((a.1 - b.1).abs());
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst absolute error {worst:e}"
        );
        for x in [
            0.0, -0.0, PI, -PI, FRAC_PI_2, -FRAC_PI_4, 1e5, -1e5, 3e5, 1e300,
        ] {
            let (a, b) = (sin_cos(x), x.sin_cos());
            assert!((a.0 - b.0).abs() <= 2.0 * f64::EPSILON, "{x}");
            assert!((a.1 - b.1).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    #[test]
    fn sin_cos4_is_sin_cos_bit_for_bit() {
        let mut next = uniform(0x0bad_cafe_f00d_1234u64);
        let bits = |(s, c): (f64, f64)| (s.to_bits(), c.to_bits());
        for k in 0..100_000 {
            let scale = if k % 2 == 0 {
                2.0 * PI
            } else {
                10f64.powf(5.5 * next().abs())
            };
            let x = [
                next() * scale,
                next() * scale,
                next() * scale,
                next() * scale,
            ];
            let (s, c) = sin_cos4(&x);
            for i in 0..4 {
                assert_eq!(bits((s[i], c[i])), bits(sin_cos(x[i])), "{x:?}");
            }
        }
        let special = [
            0.0,
            -0.0,
            PI,
            -FRAC_PI_2,
            1e5,
            -1e5,
            3e5,
            f64::NAN,
            f64::INFINITY,
        ];
        for w in special.windows(4) {
            let x = [w[0], w[1], w[2], w[3]];
            let (s, c) = sin_cos4(&x);
            for i in 0..4 {
                let r = sin_cos(x[i]);
                assert!(s[i].to_bits() == r.0.to_bits() || (s[i].is_nan() && r.0.is_nan()));
                assert!(c[i].to_bits() == r.1.to_bits() || (c[i].is_nan() && r.1.is_nan()));
            }
        }
    }

    #[test]
    fn matches_libm_atan2() {
        let mut worst = 0.0f64;
        let mut next = uniform(0x9e37_79b9_7f4a_7c15u64);
        for _ in 0..200_000 {
            let (y, x) = (
                next() * 10f64.powf(4.0 * next()),
                next() * 10f64.powf(4.0 * next()),
            );
            let (a, b) = (atan2(y, x), y.atan2(x));
            worst = worst.max((a - b).abs() / b.abs().max(1e-300));
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        for (y, x) in [
            (0.0, 1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 1.0),
            (-1.0, -1.0),
        ] {
            assert!(
                (atan2(y, x) - f64::atan2(y, x)).abs() <= 2.0 * f64::EPSILON,
                "({y}, {x})"
            );
        }
        assert_eq!(atan2(0.0, 0.0), 0.0);
    }
}
