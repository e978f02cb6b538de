//! Orthonormal tangent frames (t, b, n) per vertex: the local space the sample rays live in
//! (paper 2.1.1). Uses the branchless construction of Duff et al., "Building an Orthonormal
//! Basis, Revisited" (JCGT 2017): defined for every unit `n`, never NaN, continuous except
//! across the n.z = 0 seam's sign switch.

use glam::Vec3;

/// A right-handed orthonormal frame: `t × b = n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub t: Vec3,
    pub b: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// The frame around unit normal `n`. A non-unit `n` is normalised; a zero or non-finite `n`
    /// falls back to +Z so the result is always finite.
    pub fn from_normal(n: Vec3) -> Frame {
        let n = n.try_normalize().unwrap_or(Vec3::Z);
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { t, b: bt, n }
    }

    /// World → local (t, b, n) coordinates.
    #[inline]
    pub fn to_local(&self, v_world: Vec3) -> Vec3 {
        Vec3::new(v_world.dot(self.t), v_world.dot(self.b), v_world.dot(self.n))
    }

    /// Local (t, b, n) → world coordinates.
    #[inline]
    pub fn to_world(&self, v_local: Vec3) -> Vec3 {
        self.t * v_local.x + self.b * v_local.y + self.n * v_local.z
    }
}

/// Mirror reflection `r = d − 2 (d·n) n` (SPEC "Material"); `d` points along the travelling ray.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_right_handed_everywhere() {
        let mut worst = 0.0f32;
        let specials = [Vec3::Z, -Vec3::Z, Vec3::X, -Vec3::Y, Vec3::new(0.0, 1e-20, -1.0), Vec3::new(1e-8, 0.0, -1.0)];
        let mut dirs: Vec<Vec3> = specials.to_vec();
        for i in 0..2000 {
            // Fibonacci sphere
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / 2000.0;
            let phi = i as f32 * 2.399_963;
            let r = (1.0 - z * z).sqrt();
            dirs.push(Vec3::new(r * phi.cos(), r * phi.sin(), z));
        }
        for n in dirs {
            let f = Frame::from_normal(n);
            assert!(f.t.is_finite() && f.b.is_finite(), "{n}");
            for e in [f.t.length() - 1.0, f.b.length() - 1.0, f.t.dot(f.b), f.t.dot(f.n), f.b.dot(f.n)] {
                worst = worst.max(e.abs());
            }
            assert!((f.t.cross(f.b) - f.n).length() < 1e-4, "{n}");
            let v = Vec3::new(0.3, -0.5, 0.8);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn degenerate_normal_gives_finite_frame() {
        for n in [Vec3::ZERO, Vec3::NAN, Vec3::INFINITY] {
            let f = Frame::from_normal(n);
            assert!(f.t.is_finite() && f.b.is_finite() && f.n.is_finite());
        }
    }

    #[test]
    fn reflect_mirrors_about_normal() {
        let r = reflect(Vec3::new(1.0, -1.0, 0.0), Vec3::Y);
        assert!((r - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    }
}
