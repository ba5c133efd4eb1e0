//! `atan2` for the inverse geometry hot path.
//!
//! The rational approximation of Cephes' `atan` (S. L. Moshier, Cephes Math Library,
//! `atan.c`: range reduction to `|x| <= 0.66` and a 4/5 rational in `x^2`, relative error
//! about 1e-16), with the quadrant logic of `atan2`. It avoids the correctly-rounded (and
//! slower) libm `atan2`; tests compare it with `f64::atan2` to a few ulp.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_atan2() {
        let mut worst = 0.0f64;
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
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
