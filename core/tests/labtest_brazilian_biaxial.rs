//! Brazilian disc between rigid flat platens and the biaxial test with follower-pressure
//! confinement, end to end on small specimens (docs/physics.md §8).

mod labtest_support;

use labtest_support::*;

#[test]
fn brazilian_disc_between_flat_platens_fails_in_tension() {
    let r = run(&small_disc());
    let s = &r.summary;
    eprintln!(
        "brazilian: σ_t {:.2} MPa at ε {:.5}, cracks {} ({:?}), {}",
        s.peak_stress_mpa, s.strain_at_peak, s.cracks.total, s.cracks, s.stopped_because
    );
    assert_eq!(s.test, "brazilian");
    assert_eq!(s.stopped_because, "post_peak_drop");
    assert_summary_matches_curve(&r, 0.0);
    // σ_t = 2P/(πDt) from the platen reaction: check the conversion on the peak sample.
    let p = &r.curve.points[r.measurements.peak_index];
    let sigma = 2.0 * p.platen_force_n / (std::f64::consts::PI * 0.010 * 1.0) * 1e-6;
    assert!((sigma - s.peak_stress_mpa).abs() < 1e-9 * sigma);
    // The joint tensile strengths are 6–14 MPa; a disc fails at a fraction to ~2× of them.
    assert!(
        (3.0..30.0).contains(&s.peak_stress_mpa),
        "{}",
        s.peak_stress_mpa
    );
    assert!(s.cracks.total > 0);
    assert_eq!(s.youngs_modulus_gpa, None, "no E from a disc");
    assert_eq!(s.poisson_ratio, None, "no ν from a disc");
}

#[test]
fn confinement_raises_the_peak_deviatoric_stress() {
    let ucs = run(&small_granite("ucs"));
    let mut v = small_granite("biaxial");
    v["loading"]["confinement_mpa"] = 20.0.into();
    let bx = run(&v);
    let (q0, q) = (ucs.summary.peak_stress_mpa, bx.summary.peak_stress_mpa);
    eprintln!("peak deviator: σ₃ = 0: {q0:.1} MPa, σ₃ = 20 MPa: {q:.1} MPa");
    assert_eq!(bx.summary.stopped_because, "post_peak_drop");
    assert_summary_matches_curve(&bx, 20.0);
    assert!(q > q0 * 1.05, "confinement strengthens: {q0} → {q}");
    // The first samples carry the confinement only: the sides are pressed in.
    let early = &bx.curve.points[bx.curve.points.len() / 50];
    assert!(early.lateral_strain < 0.0 || early.axial_strain > 0.0);
}
