//! A1100 (paper Table 1) reference values, computed independently of the
//! crate with the plain (non-logarithmic) formula and checked against the
//! figures quoted in issue 4.

use approx::assert_relative_eq;
use materials::flow_stress::GAS_CONSTANT;
use materials::{presets, FlowStress, SellarsTegart, ViscosityModel};

/// Plain textbook evaluation, fine at these moderate arguments:
/// `sigma = asinh(((epsdot exp(Q/RT)) / A)^(1/n)) / alpha`, in MPa.
fn naive_sigma_mpa(epsdot: f64, t: f64) -> f64 {
    let (alpha, a, n, q) = (0.045, f64::exp(24.67), 5.66, 158_300.0);
    let z = epsdot * f64::exp(q / (GAS_CONSTANT * t));
    (z / a).powf(1.0 / n).asinh() / alpha
}

fn a1100() -> SellarsTegart {
    *presets::a1100().flow_stress()
}

/// (T K, epsdot 1/s, sigma MPa as quoted in issue 4)
const QUOTED: [(f64, f64, f64); 4] = [
    (773.0, 10.0, 26.4),
    (673.0, 10.0, 39.3),
    (773.0, 100.0, 34.4),
    (573.0, 1.0, 49.3),
];

#[test]
fn quoted_flow_stresses_within_half_a_percent() {
    let law = a1100();
    for (t, e, quoted_mpa) in QUOTED {
        let sigma_mpa = law.sigma(e, t) / 1e6;
        let rel = (sigma_mpa / quoted_mpa - 1.0).abs();
        assert!(
            rel < 5e-3,
            "T = {t} K, epsdot = {e} 1/s: sigma = {sigma_mpa} MPa vs quoted {quoted_mpa} MPa ({:.3} %)",
            100.0 * rel
        );
    }
}

#[test]
fn log_form_equals_naive_formula() {
    let law = a1100();
    for (t, e, _) in QUOTED {
        assert_relative_eq!(
            law.sigma(e, t) / 1e6,
            naive_sigma_mpa(e, t),
            max_relative = 1e-12
        );
    }
    for t in [300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 900.0] {
        for e in [1e-3, 1e-1, 1.0, 1e1, 1e3] {
            assert_relative_eq!(
                law.sigma(e, t) / 1e6,
                naive_sigma_mpa(e, t),
                max_relative = 1e-12
            );
        }
    }
}

#[test]
fn quoted_viscosity_at_773k_10_per_s() {
    let eta = presets::a1100().plastic_viscosity().eta(10.0, 773.0);
    assert!(
        (eta / 8.8e5 - 1.0).abs() < 5e-3,
        "eta = {eta} Pa s vs quoted 8.8e5 Pa s"
    );
    // and eta = sigma / (3 epsdot) exactly when no bound is active
    assert_relative_eq!(eta, a1100().sigma(10.0, 773.0) / 30.0, max_relative = 1e-15);
}

#[test]
fn zener_hollomon_and_units() {
    let law = a1100();
    assert_relative_eq!(law.alpha(), 4.5e-8, max_relative = 1e-15);
    assert_relative_eq!(law.alpha_per_mpa(), 0.045, max_relative = 1e-15);
    assert_relative_eq!(law.a(), f64::exp(24.67), max_relative = 1e-15);
    assert_eq!(law.ln_a(), 24.67);
    assert_eq!(law.n(), 5.66);
    assert_eq!(law.q(), 158_300.0);
    let ln_z = law.zener_hollomon_ln(10.0, 773.0);
    assert_relative_eq!(
        ln_z,
        10f64.ln() + 158_300.0 / (8.314 * 773.0),
        max_relative = 1e-15
    );
    assert_relative_eq!(
        law.ln_z_over_a(10.0, 773.0),
        ln_z - 24.67,
        max_relative = 1e-15
    );
    // built from A rather than ln A: same law
    let from_a = SellarsTegart::new(4.5e-8, f64::exp(24.67), 5.66, 158_300.0).unwrap();
    assert_relative_eq!(
        from_a.sigma(10.0, 773.0),
        law.sigma(10.0, 773.0),
        max_relative = 1e-13
    );
}

#[test]
fn room_temperature_and_cold_limits_do_not_overflow() {
    let law = a1100();
    // 293 K: Q/RT = 65; a 1000x higher Q or 1000x colder T would overflow
    // exp(Q/RT) in a naive evaluation.
    let s = law.sigma(1.0, 293.0);
    assert!(s.is_finite() && s > 100e6, "{s}");
    let s = law.sigma(1.0, 0.1);
    assert!(s.is_finite() && s > 1e9, "{s}");
    let s = law.sigma(1e-300, 1e-3);
    assert!(s.is_finite(), "{s}");
    // epsdot = 0 is the limit sigma -> 0; sign of epsdot ignored
    assert_eq!(law.sigma(0.0, 773.0), 0.0);
    assert_eq!(law.sigma(-10.0, 773.0), law.sigma(10.0, 773.0));
    // undefined domain -> NaN
    assert!(law.sigma(1.0, 0.0).is_nan());
    assert!(law.sigma(1.0, -5.0).is_nan());
    assert!(law.sigma(f64::NAN, 700.0).is_nan());
    assert!(law.sigma(1.0, f64::NAN).is_nan());
}

#[test]
fn inverse_law_round_trips() {
    let law = a1100();
    for (t, e, _) in QUOTED {
        let s = law.sigma(e, t);
        assert_relative_eq!(law.strain_rate(s, t), e, max_relative = 1e-10);
    }
    assert_eq!(law.strain_rate(0.0, 700.0), 0.0);
    // large-argument branch of ln sinh (alpha sigma = 25 > 20): still a round trip
    let s = 25.0 / law.alpha();
    let e = law.strain_rate(s, 800.0);
    assert!(e.is_finite() && e > 1e59, "{e}");
    assert_relative_eq!(law.sigma(e, 800.0), s, max_relative = 1e-12);
    assert!(law.strain_rate(1.0, 0.0).is_nan());
}

#[test]
fn other_presets_are_plausible() {
    // Hot-working flow stresses of Al alloys at 673 K, 1 1/s are tens of MPa,
    // and the alloy is stronger than commercially pure A1100.
    for w in [presets::aa6061(), presets::aa7075()] {
        let s = w.flow_stress().sigma(1.0, 673.0) / 1e6;
        assert!((20.0..200.0).contains(&s), "{}: {s} MPa", w.name());
    }
    let s1100 = presets::a1100().flow_stress().sigma(1.0, 673.0);
    for w in [presets::aa6061(), presets::aa7075()] {
        assert!(w.flow_stress().sigma(1.0, 673.0) > s1100, "{}", w.name());
    }
}
