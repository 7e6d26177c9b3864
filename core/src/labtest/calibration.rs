//! Calibration of the granite strength micro-parameters against Lac du Bonnet granite
//! (docs/physics.md §9: E 69 ± 5.8 GPa, ν 0.26 ± 0.04, UCS 200 ± 22 MPa, BTS 9.3 ± 1.3 MPa).
//!
//! **Procedure.** The elastic constants come from the minerals (docs/physics.md §9) and are not
//! tuned. The strengths are tuned by one transform of every joint law (the four intraphase laws
//! and the homophase and interphase boundaries alike, so the ordering "grain interiors stronger
//! than boundaries, interphase weakest" of the scene is kept), [`StrengthScaling`]:
//! f_t → s_t·f_t, c → s_c·c, φ → φ + Δφ, and G_I → s_t²·G_I, G_II → s_c²·G_II, so that every
//! joint's cohesive length E·G/f² — its brittleness — stays that of the scene.
//!
//! Because the problem is then self-similar in each strength, UCS and BTS are close to linear
//! in (s_t, s_c) at fixed Δφ: UCS ≈ a·s_t + b·s_c, BTS ≈ d·s_t + e·s_c. Two batches of ten
//! realizations per test at (1, 1) and (1, 2) gave a = 11.6, b = 88 MPa and d = 9.1,
//! e = 4.6 MPa: the UCS is carried by cohesion, but the Brazilian disc also fails largely in
//! mixed mode, so the cohesion alone drives UCS/BTS no higher than b/e ≈ 19, and UCS = 200 MPa
//! with BTS = 9.3 MPa has no solution at Δφ = 0. Raising the friction angles by 15° multiplies
//! the UCS by ≈ 1.4 at little cost in BTS, which makes the targets reachable; s_t and s_c were
//! then solved from the linear model and checked with fresh batches of ten realizations.
//!
//! **Proxy batches** (6 × 12 mm UCS and a 10 mm disc, 2 mm grains, element 1 mm, platens at
//! 0.25 m/s, about 23 grains; mean ± sd over realizations 0..n of seed 1) chose Δφ and the ratio
//! s_c/s_t = 4:
//!
//! | s_t | s_c | Δφ ° | n | E GPa | ν | UCS MPa (CoV) | n | BTS MPa | UCS/BTS |
//! |---|---|---|---|---|---|---|---|---|---|
//! | 1 | 1 | 0 | 10 | 66.8 ± 1.0 | 0.249 | 99.6 ± 11.0 (11 %) | 10 | 13.7 ± 1.7 | 7.3 |
//! | 1 | 2 | 0 | 9 | 66.6 ± 1.1 | 0.251 | 187.6 ± 13.4 (7 %) | 10 | 18.2 ± 3.3 | 10.3 |
//! | 0.25 | 1.6 | 15 | 10 | 66.0 ± 1.1 | 0.263 | 202.0 ± 24.8 (12 %) | 10 | 7.0 ± 2.4 | 29.0 |
//! | 0.5 | 1.6 | 15 | 10 | 66.2 ± 1.1 | 0.258 | 210.0 ± 25.0 (12 %) | 10 | 10.8 ± 2.7 | 19.5 |
//! | 0.4 | 1.6 | 15 | 20 | 66.4 ± 0.9 | 0.261 | 211.8 ± 20.0 (9.4 %) | 20 | 9.29 ± 1.94 | 22.8 |
//!
//! **Full size.** The shipped scenes (`scenes/ucs-granite.json`, 25 × 50 mm, 203 grains, 11 k
//! triangles; `scenes/brazilian-granite.json`, 40 mm disc, 204 grains; element 0.65 mm, their own
//! numerics) are weaker than the proxy at (0.4, 1.6, 15°): UCS 168.5 and 145.0 MPa, BTS 6.07 and
//! 7.78 MPa on realizations 0 and 1 (size effect and a finer mesh). Both strengths are close to
//! linear in a common factor k on (s_t, s_c); UCS asked for k = 200 / 156.8 = 1.28 and BTS for
//! 9.3 / 6.93 = 1.34, so k = 1.32 gave (0.528, 2.112, +15°), the first shipped set, checked on
//! realizations 0–9 of each scene (the disc then at 0.5 m/s):
//!
//! | model | n | E GPa | ν | UCS MPa (CoV) | n | BTS MPa (CoV) | UCS/BTS |
//! |---|---|---|---|---|---|---|---|
//! | **GBM (the scenes)** | 10 | **66.3 ± 0.3** | **0.269 ± 0.004** | **205.7 ± 12.7 (6.2 %)** | 10 | **9.04 ± 1.05 (11.7 %)** | **22.8** |
//! | GBM, re-run after the speed-ups (q = 0.1, mean-transit ramp, Hilbert order) | 10 | 66.3 ± 0.3 | 0.269 ± 0.004 | 205.8 ± 13.0 (6.3 %) | 10 | 9.06 ± 1.04 (11.5 %) | 22.7 |
//! | GBM, re-run after the contact-area fix | 10 | 66.3 ± 0.3 | 0.269 ± 0.004 | 205.8 ± 13.0 (6.3 %) | 10 | 9.06 ± 1.04 (11.5 %) | 22.7 |
//! | Lac du Bonnet | | 69 ± 5.8 | 0.26 ± 0.04 | 200 ± 22 (11 %) | | 9.3 ± 1.3 (14 %) | ≈ 21 |
//!
//! Every mean lies within one standard deviation of Lac du Bonnet, the CoV of UCS is below the
//! lab's and UCS/BTS is between 10 and 25. In the first two batches 4 and 5 of the 10 UCS runs
//! ended with `energy_growth_after_peak` (their peaks stand): a spurious contact energy where
//! crack faces share a line, fixed in [`crate::contact::narrow::overlap_area`]. In the third
//! every run ends at the post-peak drop. The conventional model with the same laws
//! (`grains.model = "none"`) is compared in the README ("GBM against conventional FDEM").
//!
//! **Quasi-static re-fit.** That set matched the lab at the shipped numerics, but a lab test is
//! quasi-static. Against a reference converged in mesh and in loading rate (README, "Speed
//! against error": h = 0.416 mm, platens at 0.125 m/s; six realizations of seed 2) the shipped
//! UCS scene read +6.1 % high and the disc at 0.5 m/s +23 %, nearly all of it loading rate; at
//! 0.25 m/s the disc read +4.8 %. So the disc now loads at 0.25 m/s (its kinetic energy before
//! the peak fell from up to 16 % of the work to under 5 %), and the strengths were re-fitted so
//! that the *rock* matches the lab: the shipped runs aim at the lab means lifted by those
//! measured biases, UCS 200 × 1.061 = 212.2 MPa and BTS 9.3 × 1.048 = 9.75 MPa. Batches of
//! realizations 0–9 of seed 1 (UCS at 0.5 m/s, the disc at 0.25 m/s), mean ± sd:
//!
//! | s_t | s_c | UCS MPa | BTS MPa |
//! |---|---|---|---|
//! | 0.528 | 2.112 | 206.3 ± 12.0 | 7.90 ± 1.25 |
//! | 0.715 | 2.112 | 207.7 ± 11.1 | 9.90 ± 1.41 |
//! | **0.695** | **2.16** | **212.1 ± 11.2** | **9.70 ± 1.37** |
//!
//! At full size BTS is carried by s_t (≈ 10.7 MPa per unit) and hardly by s_c, UCS by s_c (the
//! tensile step moved it by 7.7 MPa per unit of s_t), so one step of the linear model per
//! factor landed both within 0.5 % of their aims: [`StrengthScaling::GRANITE`] =
//! (0.695, 2.16, +15°). Every joint's brittleness is kept, as before. The last row is the shipped
//! scenes (README, "Granite calibration"). The same study on these strengths, six realizations,
//! measures the biases at +7.1 % (UCS) and +4.3 % (BTS), within the ±4 and ±9 points (95 %) six
//! realizations resolve, so no second re-fit was made.

use crate::scene::{JointLaw, Scene};

/// The transform of every joint law used by the calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrengthScaling {
    /// Factor on every tensile strength f_t (G_I scales with its square), –.
    pub tensile: f64,
    /// Factor on every cohesion c (G_II scales with its square), –.
    pub cohesion: f64,
    /// Added to every friction angle, degrees.
    pub friction_add_deg: f64,
}

impl StrengthScaling {
    /// The values chosen for the granite scenes: the quasi-static re-fit (see the module docs
    /// and the README, "Granite calibration").
    pub const GRANITE: StrengthScaling = StrengthScaling {
        tensile: 0.695,
        cohesion: 2.16,
        friction_add_deg: 15.0,
    };

    /// The conventional model's own calibration (`grains.model = "none"`): every law of the
    /// granite scenes × 0.858 in strength, the ratio of the GBM's UCS to the conventional
    /// model's with the GBM's laws (205.8 / 239.8 MPa, realizations 0–9 and 0–4). It gave a UCS
    /// of 207.7 ± 4.3 MPa over realizations 0–9 (README, "GBM against conventional FDEM").
    /// Kept at the quasi-static re-fit of [`StrengthScaling::GRANITE`]: with the new laws it
    /// gives 214.3 ± 4.4 MPa against the GBM's 212.1 ± 11.2 MPa, 1 % apart.
    pub const CONVENTIONAL: StrengthScaling = StrengthScaling {
        tensile: 0.858,
        cohesion: 0.858,
        friction_add_deg: 0.0,
    };

    fn law(&self, j: &mut JointLaw) {
        j.tensile_strength_mpa *= self.tensile;
        j.cohesion_mpa *= self.cohesion;
        j.friction_angle_deg += self.friction_add_deg;
        j.fracture_energy_i_j_m2 *= self.tensile * self.tensile;
        j.fracture_energy_ii_j_m2 *= self.cohesion * self.cohesion;
    }

    /// Apply to every joint law of `scene` (phases and boundaries).
    pub fn apply(&self, scene: &mut Scene) {
        for p in &mut scene.phases {
            let mut j = p.joint();
            self.law(&mut j);
            p.tensile_strength_mpa = j.tensile_strength_mpa;
            p.cohesion_mpa = j.cohesion_mpa;
            p.friction_angle_deg = j.friction_angle_deg;
            p.fracture_energy_i_j_m2 = j.fracture_energy_i_j_m2;
            p.fracture_energy_ii_j_m2 = j.fracture_energy_ii_j_m2;
        }
        self.law(&mut scene.boundaries.homophase);
        self.law(&mut scene.boundaries.interphase);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Scene {
        Scene::from_json_str(text).unwrap()
    }

    fn laws(s: &Scene) -> Vec<JointLaw> {
        let mut v: Vec<JointLaw> = s.phases.iter().map(|p| p.joint()).collect();
        v.push(s.boundaries.homophase);
        v.push(s.boundaries.interphase);
        v
    }

    /// Every joint law of `a` equals `b`'s to the relative tolerance `tol`.
    fn assert_laws_close(a: &Scene, b: &Scene, tol: f64) {
        let close = |x: f64, y: f64| (x - y).abs() <= tol * y.abs().max(1e-12);
        for (a, b) in laws(a).iter().zip(laws(b)) {
            assert!(
                close(a.tensile_strength_mpa, b.tensile_strength_mpa)
                    && close(a.cohesion_mpa, b.cohesion_mpa)
                    && close(a.friction_angle_deg, b.friction_angle_deg)
                    && close(a.fracture_energy_i_j_m2, b.fracture_energy_i_j_m2)
                    && close(a.fracture_energy_ii_j_m2, b.fracture_energy_ii_j_m2),
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn the_shipped_granite_scenes_are_the_calibrated_transform_of_the_mineral_laws() {
        for (base, shipped) in [
            (
                include_str!("../../../scenes/calibration/ucs-granite-uncalibrated.json"),
                include_str!("../../../scenes/ucs-granite.json"),
            ),
            (
                include_str!("../../../scenes/calibration/brazilian-granite-uncalibrated.json"),
                include_str!("../../../scenes/brazilian-granite.json"),
            ),
        ] {
            let mut s = scene(base);
            StrengthScaling::GRANITE.apply(&mut s);
            assert_laws_close(&s, &scene(shipped), 1e-4);
        }
    }

    #[test]
    fn the_conventional_scenes_are_their_own_calibration_of_the_granite() {
        for (granite, conventional) in [
            (
                include_str!("../../../scenes/ucs-granite.json"),
                include_str!("../../../scenes/calibration/ucs-conventional.json"),
            ),
            (
                include_str!("../../../scenes/brazilian-granite.json"),
                include_str!("../../../scenes/calibration/brazilian-conventional.json"),
            ),
        ] {
            let mut s = scene(granite);
            StrengthScaling::CONVENTIONAL.apply(&mut s);
            let c = scene(conventional);
            assert_eq!(c.grains.model, crate::scene::GrainModel::None);
            assert_laws_close(&s, &c, 1e-12);
            // Everything else is the granite scene's.
            s.grains.model = c.grains.model;
            (s.phases, s.boundaries) = (c.phases.clone(), c.boundaries.clone());
            assert_eq!(s, c);
        }
    }

    #[test]
    fn every_granite_set_up_carries_the_shipped_laws() {
        // The study's references, the front's set-ups and the small CI specimen vary numerics,
        // mesh, size or loading, never the rock: a re-fit of the shipped scenes must reach them.
        let shipped = scene(include_str!("../../../scenes/ucs-granite.json"));
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
        let mut paths = vec![
            root.join("small-ucs-granite.json"),
            root.join("calibration/ucs-granite-study-reference.json"),
            root.join("calibration/brazilian-granite-study-reference.json"),
        ];
        let mut front: Vec<_> = std::fs::read_dir(root.join("front"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        front.sort();
        assert!(front.len() >= 10, "{front:?}");
        paths.extend(front);
        for p in &paths {
            let s = scene(&std::fs::read_to_string(p).unwrap());
            assert_eq!(laws(&s), laws(&shipped), "{}", p.display());
        }
    }

    #[test]
    fn scaling_keeps_the_order_of_the_laws_and_their_brittleness() {
        let before = scene(include_str!(
            "../../../scenes/calibration/ucs-granite-uncalibrated.json"
        ));
        let mut s = before.clone();
        StrengthScaling::GRANITE.apply(&mut s);
        s.validate().unwrap();
        let (a, b) = (&before.boundaries.interphase, &s.boundaries.interphase);
        let g = StrengthScaling::GRANITE;
        assert_eq!(b.tensile_strength_mpa, g.tensile * a.tensile_strength_mpa);
        assert_eq!(b.cohesion_mpa, g.cohesion * a.cohesion_mpa);
        assert_eq!(
            b.friction_angle_deg,
            a.friction_angle_deg + g.friction_add_deg
        );
        // G/f² unchanged: the cohesive length of every joint is kept.
        let l = |j: &JointLaw| j.fracture_energy_i_j_m2 / j.tensile_strength_mpa.powi(2);
        assert!((l(a) - l(b)).abs() < 1e-12 * l(a));
        assert!(s.boundaries.interphase.tensile_strength_mpa < s.phases[0].tensile_strength_mpa);
    }
}
