//! $\sin q$ and $\cos q$ of a joint angle, inlined where the chain's kinematics turn
//! each joint: the library call (glibc's `sincos`, about 110 instructions behind a call)
//! was a fifth of the world-frame kinematics of the six-axis robot.
//!
//! # Method
//! Reduction by $\pi/2$ (Cody & Waite, *Software Manual for the Elementary Functions*,
//! 1980, ch. 8): $k = \mathrm{round}(2q/\pi)$ and $r = q - k\pi/2$ with $\pi/2$ in three
//! parts, the first two of at most 33 significant bits, so that $kP_1$ and $kP_2$ are exact for
//! $|k| < 2^{20}$ and $q - kP_1$ is exact (Sterbenz); $|r| \le \pi/4$, to within its last
//! rounding. Then the Taylor series on $|r| \le \pi/4$, through $r^{17}$ for the sine and
//! $r^{18}$ for the cosine, whose first omitted terms are below $10^{-19}$, and the
//! quadrant $k \bmod 4$ swaps and negates them.
//!
//! The result is within 1 ulp of glibc's for $|q| < 64$ (ten turns either way) and 2 ulp
//! up to $10^5$ (the tests measure it against the platform's C library on random and edge
//! angles; glibc's own error is about half an ulp, so this one's is about 1.4 ulp at
//! most: $r$ is rounded once, where fdlibm carries it as two doubles); the library's
//! own result is used for $|q| > 10^5$ (past every joint's range, where the reduction
//! would need more parts of $\pi/2$), for non-finite $q$, and $\sin q = q$, $\cos q = 1$
//! for $|q| < 10^{-8}$, where they are the correctly rounded values (and the sign of a
//! zero is kept).

/// $\pi/2 = P_1 + P_2 + P_3$ to about 120 bits; $P_1$, $P_2$ of at most 33 significant
/// bits (31 and 32).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;

/// $1.5 \cdot 2^{52}$: $(v + R) - R$ rounds $v$ to the nearest integer for $|v| < 2^{51}$.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// The largest $|q|$ reduced here.
const LIMIT: f64 = 1.0e5;

/// Below this $|q|$, $\sin q = q$ and $\cos q = 1$ to the last bit.
const TINY: f64 = 1.0e-8;

// 1/n! (n! < 2^53 for n <= 18, so each is the correctly rounded reciprocal)
const F3: f64 = 1.0 / 6.0;
const F4: f64 = 1.0 / 24.0;
const F5: f64 = 1.0 / 120.0;
const F6: f64 = 1.0 / 720.0;
const F7: f64 = 1.0 / 5_040.0;
const F8: f64 = 1.0 / 40_320.0;
const F9: f64 = 1.0 / 362_880.0;
const F10: f64 = 1.0 / 3_628_800.0;
const F11: f64 = 1.0 / 39_916_800.0;
const F12: f64 = 1.0 / 479_001_600.0;
const F13: f64 = 1.0 / 6_227_020_800.0;
const F14: f64 = 1.0 / 87_178_291_200.0;
const F15: f64 = 1.0 / 1_307_674_368_000.0;
const F16: f64 = 1.0 / 20_922_789_888_000.0;
const F17: f64 = 1.0 / 355_687_428_096_000.0;
const F18: f64 = 1.0 / 6_402_373_705_728_000.0;

/// $(\sin q, \cos q)$, within 1 ulp of [`f64::sin_cos`] for $|q| < 64$ (see the module
/// docs).
#[inline(always)]
pub(crate) fn sin_cos(q: f64) -> (f64, f64) {
    let a = q.abs();
    if a.is_nan() || a > LIMIT {
        return q.sin_cos();
    }
    if a < TINY {
        return (q, 1.0);
    }
    let k = (q * std::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = ((q - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    let odd = -F3 + z * (F5 + z * (-F7 + z * (F9 + z * (-F11 + z * (F13 + z * (-F15 + z * F17))))));
    let s = r + r * z * odd;
    let even =
        F4 + z * (-F6 + z * (F8 + z * (-F10 + z * (F12 + z * (-F14 + z * (F16 - z * F18))))));
    let c = 1.0 - (0.5 * z - z * z * even);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::sin_cos;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Units in the last place between `a` and the library's `b` (of `b`'s spacing, so
    /// that it means the same for values near zero; infinite for a different sign).
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        if a.signum() != b.signum() {
            return f64::INFINITY;
        }
        let spacing = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / spacing
    }

    fn worst(qs: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut w = (0.0_f64, 0.0);
        for q in qs {
            let ((s, c), (s0, c0)) = (sin_cos(q), q.sin_cos());
            let e = ulps(s, s0).max(ulps(c, c0));
            if e > w.0 {
                w = (e, q);
            }
        }
        w
    }

    #[test]
    fn sine_and_cosine_are_within_an_ulp_of_the_library_over_ten_turns() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // one ulp over ten turns either way, two up to the limit
        for (range, bound) in [(4.0, 1.0), (64.0, 1.0), (1.0e5, 2.0)] {
            let (e, q) = worst((0..200_000).map(|_| rng.random_range(-range..range)));
            assert!(e <= bound, "{e} ulp at q = {q:e} (|q| < {range})");
        }
        // near the multiples of π/4 (the quadrants' edges and the zeros of sin and cos),
        // a few ulp either side
        let (e, q) = worst((1..=4000).flat_map(|k| {
            let m = k as f64 * std::f64::consts::FRAC_PI_4;
            (-3_i64..=3).flat_map(move |d| {
                let q = f64::from_bits((m.to_bits() as i64 + d) as u64);
                [q, -q]
            })
        }));
        assert!(e <= 1.0, "{e} ulp at q = {q:e} (near k π/4)");
        // small angles on both sides of the cut-off
        let (e, q) = worst(
            (0..2000)
                .map(|i| 1e-10 * 1.01_f64.powi(i))
                .flat_map(|q| [q, -q]),
        );
        assert!(e <= 1.0, "{e} ulp at q = {q:e} (small)");
        // below the cut-off, the correctly rounded values themselves
        let tiny = (0..800)
            .map(|i| 1e-300 * 2.5_f64.powi(i))
            .filter(|q| *q < 1e-8);
        let (e, q) = worst(tiny.flat_map(|q| [q, -q]));
        assert_eq!(e, 0.0, "at q = {q:e} (below the cut-off)");
    }

    #[test]
    fn zeros_keep_their_sign_and_large_or_non_finite_angles_are_the_library_s() {
        assert_eq!(sin_cos(0.0).0.to_bits(), 0.0_f64.to_bits());
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0_f64).to_bits());
        assert_eq!(sin_cos(0.0).1, 1.0);
        for q in [1.0e5 * (1.0 + f64::EPSILON), -3.0e7, 1.0e300] {
            assert_eq!(sin_cos(q), q.sin_cos(), "q = {q:e}");
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
}
