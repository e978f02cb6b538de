//! The signed octahedral map of unit vectors (Cigolle, Donow, Evangelakos, Mara, McGuire,
//! Meyer, "A Survey of Efficient Representations for Independent Unit Vectors", JCGT 2014),
//! quantised to 2 × 8 bits ("oct16"), with the paper's "precise" encoder that picks, among the
//! four codes around the continuous point, the one that decodes nearest to the input.
//!
//! One of the two exit encodings of table format v2 (`docs/table-format.md`). The in-memory
//! table keeps lat-long indices ([`crate::dirs::ExitQuantizer`]), so an `oct16` file is decoded
//! back into that grid on read.
//!
//! The octahedron is folded about world Z: the code (u, v) holds the map's (x, y) on
//! [−1, 1]², byte b standing for −1 + 2b / 255.

use glam::{Vec2, Vec3};

/// Largest angle between a unit vector and its `oct16` decoding, measured over 10⁶ Fibonacci
/// directions by `octahedral_error_is_bounded`: 0.631° (lat-long 256 × 127 + 2: 0.995°).
pub const OCT16_MAX_ERROR_DEG: f32 = 0.64;

/// Continuous octahedral map: unit vector → [−1, 1]².
fn to_oct(d: Vec3) -> Vec2 {
    let p = Vec2::new(d.x, d.y) / (d.x.abs() + d.y.abs() + d.z.abs()).max(f32::MIN_POSITIVE);
    if d.z < 0.0 {
        let sign = Vec2::new(if p.x >= 0.0 { 1.0 } else { -1.0 }, if p.y >= 0.0 { 1.0 } else { -1.0 });
        (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign
    } else {
        p
    }
}

/// Inverse of [`to_oct`]: [−1, 1]² → unit vector.
fn from_oct(e: Vec2) -> Vec3 {
    let z = 1.0 - e.x.abs() - e.y.abs();
    let (x, y) = if z < 0.0 {
        let sx = if e.x >= 0.0 { 1.0 } else { -1.0 };
        let sy = if e.y >= 0.0 { 1.0 } else { -1.0 };
        ((1.0 - e.y.abs()) * sx, (1.0 - e.x.abs()) * sy)
    } else {
        (e.x, e.y)
    };
    Vec3::new(x, y, z).normalize()
}

#[inline]
fn byte_to_unit(b: u8) -> f32 {
    -1.0 + 2.0 * b as f32 / 255.0
}

/// The `oct16` code of `d` (need not be unit; zero encodes as +Z).
pub fn encode_oct16(d: Vec3) -> [u8; 2] {
    let d = d.normalize_or(Vec3::Z);
    let e = to_oct(d);
    // Precise encoding: try the four codes around the continuous point
    let fx = ((e.x + 1.0) * 127.5).clamp(0.0, 255.0);
    let fy = ((e.y + 1.0) * 127.5).clamp(0.0, 255.0);
    let (x0, y0) = (fx.floor() as u8, fy.floor() as u8);
    let mut best = [x0, y0];
    let mut best_dot = f32::NEG_INFINITY;
    for dx in 0..=1u8 {
        for dy in 0..=1u8 {
            let c = [x0.saturating_add(dx), y0.saturating_add(dy)];
            let dot = decode_oct16(c).dot(d);
            if dot > best_dot {
                best_dot = dot;
                best = c;
            }
        }
    }
    best
}

/// The unit vector of an `oct16` code. Every code is valid.
pub fn decode_oct16(c: [u8; 2]) -> Vec3 {
    from_oct(Vec2::new(byte_to_unit(c[0]), byte_to_unit(c[1])))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fib(i: usize, n: usize) -> Vec3 {
        let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let phi = i as f32 * 2.399_963;
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn octahedral_error_is_bounded() {
        let n = 1_000_000;
        let mut max_deg = 0.0f32;
        for i in 0..n {
            let d = fib(i, n);
            let back = decode_oct16(encode_oct16(d));
            max_deg = max_deg.max(back.dot(d).clamp(-1.0, 1.0).acos().to_degrees());
        }
        assert!(max_deg <= OCT16_MAX_ERROR_DEG, "max error {max_deg}°");
        // The poles and axes, where the fold is, are still accurate.
        for d in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y, Vec3::NEG_Z] {
            assert!(decode_oct16(encode_oct16(d)).dot(d) > 0.9999, "{d}");
        }
    }
}
