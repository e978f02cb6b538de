//! Scalar helpers for the per-pixel lookups (a pixel's environment lookups and its three
//! corners' sample cells). On x86-64's baseline, SSE2, which the renderers are built for,
//! `f32::floor` is a call into libm, `f32::rem_euclid` a call to `fmodf`, an index's
//! `rem_euclid` a 64-bit division, and libm's `atan2f` and `acosf`, correct to half an ulp over
//! the whole range, cost ~100 instructions each. [`floor`], [`wrap_once`] and [`wrap_index`] are
//! bit for bit the methods they stand for; [`atan2`] and [`acos`] are polynomials within 5e-7
//! rad (a few ulps; tested), far inside what a lookup resolves (a sample cell is 0.1 rad, a
//! texel of a 4k map 1.5e-3 rad). With them and `table-pixel`'s shortcuts (`table::k1`), that
//! mode went from 1.17–1.44 to 1.13–1.26 × `envmap` (docs/figures.md, "`table-pixel` on the
//! CPU, 2026-12-22"). Written here because the crates for it trade far more precision:
//! `micromath`'s and `fast-math`'s atan2 are off by up to 2e-3 and 4e-3 rad.

/// `x.floor()`, for every `f32` (±0, NaN and ±∞ included), without the libm call.
#[inline]
pub fn floor(x: f32) -> f32 {
    // From 2^23 up every f32 is a whole number; NaN and the infinities fail the test too
    if !(x.abs() < 8_388_608.0) {
        return x;
    }
    // Truncation toward zero is exact below 2^23; the sign keeps floor(−0) = −0; one less
    // where that rounded up (x < 0), as a select rather than a branch on x's sign
    let t = (x as i32 as f32).copysign(x);
    select(t > x, t - 1.0, t)
}

/// `x.rem_euclid(period)` for `|x| < period` (an angle from `atan2` against 2π, say), without
/// the `fmodf` call: there `x % period` is `x` itself.
#[inline]
pub fn wrap_once(x: f32, period: f32) -> f32 {
    debug_assert!(!(x.abs() >= period), "{x} is not within one period {period}");
    if x < 0.0 {
        x + period
    } else {
        x
    }
}

/// `i.rem_euclid(n)` for n > 0, without a division where i lies within one period of [0, n)
/// (a texel or azimuth index one step past either end), which is every call on the hot paths:
/// a 64-bit division costs up to 45 cycles, more than the rest of an environment lookup.
#[inline]
pub fn wrap_index(i: i64, n: usize) -> usize {
    let n = n as i64;
    let r = if i < 0 {
        i + n
    } else if i >= n {
        i - n
    } else {
        i
    };
    if (0..n).contains(&r) {
        r as usize
    } else {
        i.rem_euclid(n) as usize
    }
}

/// atan2(y, x) (radians in [−π, π]) within 3e-7 rad: Abramowitz & Stegun 4.4.49 for atan on
/// [0, 1] (error 2e-8 rad, so f32 round-off dominates) and octant folding. atan2(±0, ±0) is 0.
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = a * a;
    // Estrin's scheme (pairs first) rather than Horner's: a shorter chain of dependent steps
    let p = [-0.333_331_45, 0.199_935_51, -0.142_088_99, 0.106_562_64, -0.075_289_64, 0.042_909_61, -0.016_165_737, 0.002_866_225_7];
    let s2 = s * s;
    let s4 = s2 * s2;
    let low = (p[0] + s * p[1]) + s2 * (p[2] + s * p[3]);
    let high = (p[4] + s * p[5]) + s2 * (p[6] + s * p[7]);
    let r = a + a * s * (low + s4 * high);
    // The octant's corrections as selects, not branches: the signs of neighbouring lookups'
    // directions vary from pixel to pixel, and a mispredicted branch costs more than the
    // polynomial
    let r = select(ay > ax, std::f32::consts::FRAC_PI_2 - r, r);
    let r = select(x < 0.0, std::f32::consts::PI - r, r);
    select(y < 0.0, -r, r)
}

/// `if c { a } else { b }` by masks, so that the compiler emits no branch.
#[inline(always)]
fn select(c: bool, a: f32, b: f32) -> f32 {
    let m = 0u32.wrapping_sub(u32::from(c));
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// acos(x) for x in [−1, 1] (radians in [0, π]) within 5e-7 rad (3 ulps of π): Abramowitz & Stegun 4.4.46,
/// √(1 − |x|) times a polynomial (error 2e-8 rad), mirrored for x < 0. NaN outside [−1, 1].
#[inline]
pub fn acos(x: f32) -> f32 {
    let a = x.abs();
    let p = [1.570_796_3, -0.214_598_8, 0.088_978_99, -0.050_174_303, 0.030_891_88, -0.017_088_126, 0.006_670_09, -0.001_262_491_1];
    let a2 = a * a;
    let a4 = a2 * a2;
    let low = (p[0] + a * p[1]) + a2 * (p[2] + a * p[3]);
    let high = (p[4] + a * p[5]) + a2 * (p[6] + a * p[7]);
    let r = (1.0 - a).sqrt() * (low + a4 * high);
    select(x < 0.0, std::f32::consts::PI - r, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every f32 whose bits are a multiple of a prime stride (about 4 M values across the whole
    /// range, both signs, subnormals, NaNs and infinities), and the edges around whole numbers.
    fn samples() -> impl Iterator<Item = f32> {
        let edges = (-40..40).flat_map(|i| {
            let w = i as f32 * 0.25;
            [w, f32::from_bits(w.to_bits().wrapping_add(1)), f32::from_bits(w.to_bits().wrapping_sub(1))]
        });
        (0..=u32::MAX).step_by(1021).map(f32::from_bits).chain(edges).chain([8_388_607.5, -8_388_607.5, 8_388_608.0, -0.0, 0.0])
    }

    #[test]
    fn floor_is_f32_floor_bit_for_bit() {
        for x in samples() {
            let (got, want) = (floor(x), x.floor());
            assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "floor({x:e}) = {got:e}, not {want:e}");
        }
    }

    #[test]
    fn wrap_once_is_rem_euclid_within_one_period() {
        for period in [std::f32::consts::TAU, 1.0] {
            for x in samples().filter(|x| x.abs() < period) {
                assert_eq!(wrap_once(x, period).to_bits(), x.rem_euclid(period).to_bits(), "{x:e} mod {period}");
            }
        }
    }

    #[test]
    fn wrap_index_is_rem_euclid() {
        for n in [1usize, 3, 16, 2048] {
            for i in -5 * n as i64 - 3..5 * n as i64 + 3 {
                assert_eq!(wrap_index(i, n) as i64, i.rem_euclid(n as i64), "{i} mod {n}");
            }
        }
        assert_eq!(wrap_index(i64::MIN, 7) as i64, i64::MIN.rem_euclid(7));
    }

    #[test]
    fn atan2_is_within_3e_7_rad_all_round() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let t = (i as f64 / 200_000.0 - 0.5) * std::f64::consts::TAU;
            for r in [1e-3f64, 1.0, 7.5e4] {
                let (y, x) = ((r * t.sin()) as f32, (r * t.cos()) as f32);
                worst = worst.max((atan2(y, x) as f64 - (y as f64).atan2(x as f64)).abs());
            }
        }
        assert!(worst < 3e-7, "{worst:e}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert_eq!(atan2(0.0, -1.0), std::f32::consts::PI);
        assert_eq!(atan2(1.0, 0.0), std::f32::consts::FRAC_PI_2);
    }

    #[test]
    fn acos_is_within_5e_7_rad_on_the_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=400_000 {
            let x = (i as f32 / 200_000.0 - 1.0).clamp(-1.0, 1.0);
            worst = worst.max((acos(x) as f64 - (x as f64).acos()).abs());
        }
        for x in [1.0f32, -1.0, 0.0, 1.0 - f32::EPSILON, -1.0 + f32::EPSILON] {
            worst = worst.max((acos(x) as f64 - (x as f64).acos()).abs());
        }
        assert!(worst < 5e-7, "{worst:e}");
        assert!(acos(1.5).is_nan() && acos(f32::NAN).is_nan());
    }
}
