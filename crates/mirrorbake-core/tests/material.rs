//! The conductor Fresnel term against closed forms and against an independent evaluation with
//! complex arithmetic; presets and bad input.

use mirrorbake_core::glam::Vec3;
use mirrorbake_core::material::{fresnel_conductor, Material, PRESETS};

/// Minimal complex numbers, for the textbook form of the Fresnel equations.
#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn sqrt(self) -> C {
        let r = (self.0 * self.0 + self.1 * self.1).sqrt();
        let re = ((r + self.0) * 0.5).sqrt();
        let im = ((r - self.0) * 0.5).sqrt().copysign(self.1);
        C(re, im)
    }
    fn norm2(self) -> f64 {
        self.0 * self.0 + self.1 * self.1
    }
}

/// r_s = (cos − √(η² − sin²)) / (cos + √(η² − sin²)), r_p = (η² cos − √…) / (η² cos + √…),
/// F = (|r_s|² + |r_p|²) / 2 with η = n + i k: the same physics, written independently.
fn textbook(c: f64, n: f64, k: f64) -> f64 {
    let eta = C(n, k);
    let eta2 = eta.mul(eta);
    let root = eta2.sub(C(1.0 - c * c, 0.0)).sqrt();
    let cc = C(c, 0.0);
    let rs = cc.sub(root).div(cc.add(root));
    let rp = eta2.mul(cc).sub(root).div(eta2.mul(cc).add(root));
    0.5 * (rs.norm2() + rp.norm2())
}

#[test]
fn the_formula_matches_the_textbook_fresnel_equations() {
    for p in PRESETS.iter().filter(|p| p.name != "mirror") {
        for ch in 0..3 {
            for i in 0..=200 {
                let c = i as f64 / 200.0;
                let ours = fresnel_conductor(c as f32, p.eta[ch], p.k[ch]) as f64;
                let theirs = if i == 0 { 1.0 } else { textbook(c, p.eta[ch] as f64, p.k[ch] as f64) };
                assert!((ours - theirs).abs() < 2e-6, "{} channel {ch} cos {c}: {ours} vs {theirs}", p.name);
                assert!((0.0..=1.0).contains(&ours));
            }
        }
    }
}

#[test]
fn closed_forms() {
    // eta = 1, k = 0 is vacuum: nothing reflects, at any angle short of grazing
    for c in [1.0f32, 0.8, 0.5, 0.2, 0.05] {
        assert!(fresnel_conductor(c, 1.0, 0.0).abs() < 1e-7, "cos {c}");
    }
    // Normal incidence: ((n − 1)² + k²) / ((n + 1)² + k²); grazing: 1
    let gold = Material::preset("gold").unwrap();
    let Material::Conductor { eta, k } = gold else { panic!() };
    for ch in 0..3 {
        let (n, k) = (eta[ch], k[ch]);
        let f0 = ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        assert!((gold.f0()[ch] - f0).abs() < 1e-6);
        assert_eq!(fresnel_conductor(0.0, n, k), 1.0);
    }
    // Gold is yellow: red > green > blue at every angle before grazing
    for i in 1..20 {
        let f = gold.reflectance(i as f32 / 20.0);
        assert!(f.x > f.y && f.y > f.z, "{f}");
    }
    assert_eq!(Material::Mirror.reflectance(0.0), Vec3::ONE);
    assert_eq!(Material::Mirror.reflectance(1.0), Vec3::ONE);
}

#[test]
fn presets_parse_and_print_their_names() {
    for p in PRESETS {
        let m = Material::preset(p.name).unwrap();
        assert_eq!(m.to_string(), p.name);
        assert_eq!(Material::preset(&p.name.to_uppercase()).unwrap(), m);
    }
    assert_eq!(Material::preset("aluminum").unwrap(), Material::preset("aluminium").unwrap());
    let custom = Material::conductor(Vec3::new(0.2, 0.9, 1.1), Vec3::new(3.9, 2.5, 2.1)).unwrap();
    assert!(custom.to_string().starts_with("conductor eta 0.2,0.9,1.1"), "{custom}");
}

#[test]
fn bad_materials_are_refused_with_a_reason() {
    let e = Material::preset("unobtainium").unwrap_err();
    assert!(e.contains("unobtainium") && e.contains("gold") && e.contains("copper") && e.contains("mirror"), "{e}");
    let e = Material::conductor(Vec3::new(0.2, -0.1, 1.0), Vec3::ONE).unwrap_err();
    assert!(e.contains("eta") && e.contains("green"), "{e}");
    let e = Material::conductor(Vec3::ONE, Vec3::new(f32::NAN, 1.0, 1.0)).unwrap_err();
    assert!(e.contains("k =") && e.contains("red"), "{e}");
    assert!(Material::conductor(Vec3::ONE, Vec3::new(1.0, 1.0, f32::INFINITY)).is_err());
    assert!(Material::conductor(Vec3::new(1.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0)).unwrap_err().contains("both 0"));
}
