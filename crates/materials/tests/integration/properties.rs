//! Property-based tests: monotonicity of the flow stress law and robustness
//! (finite, positive viscosity) of the regularised viscosity.

use materials::{presets, FlowStress, PlasticViscosity, SellarsTegart, ViscosityModel, Workpiece};
use proptest::prelude::*;

fn workpieces() -> [Workpiece; 3] {
    [presets::a1100(), presets::aa6061(), presets::aa7075()]
}

/// Strain rate, log-uniform over the fitted range 1e-2..1e3 1/s.
fn epsdot_fitted() -> impl Strategy<Value = f64> {
    (1e-2f64.ln()..1e3f64.ln()).prop_map(f64::exp)
}

/// Any f64 at all, weighted towards the special values.
fn any_input() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => any::<f64>(),
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MIN_POSITIVE),
        1 => Just(f64::MAX),
        1 => Just(1e-300),
        1 => Just(1e300),
        1 => Just(1e6),
        1 => -1e4f64..1e4,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn sigma_strictly_rises_with_strain_rate(
        e in epsdot_fitted(),
        ratio in 1e-6f64..10.0,
        t in 500.0f64..900.0,
    ) {
        for w in workpieces() {
            let law = w.flow_stress();
            let (s1, s2) = (law.sigma(e, t), law.sigma(e * (1.0 + ratio), t));
            prop_assert!(s2 > s1, "{}: sigma({e}) = {s1} >= sigma({}) = {s2}", w.name(), e * (1.0 + ratio));
        }
    }

    #[test]
    fn sigma_strictly_falls_with_temperature(
        e in epsdot_fitted(),
        t in 500.0f64..900.0,
        dt in 1e-3f64..100.0,
    ) {
        for w in workpieces() {
            let law = w.flow_stress();
            let (s1, s2) = (law.sigma(e, t), law.sigma(e, t + dt));
            prop_assert!(s2 < s1, "{}: sigma(T={t}) = {s1} <= sigma(T={}) = {s2}", w.name(), t + dt);
        }
    }

    #[test]
    fn sigma_is_positive_and_finite_in_physical_domain(
        e in (1e-300f64.ln()..1e300f64.ln()).prop_map(f64::exp),
        t in 1.0f64..1e6,
    ) {
        for w in workpieces() {
            let s = w.flow_stress().sigma(e, t);
            prop_assert!(s.is_finite() && s > 0.0, "{}: sigma({e}, {t}) = {s}", w.name());
        }
    }

    #[test]
    fn inverse_round_trip(e in epsdot_fitted(), t in 500.0f64..900.0) {
        for w in workpieces() {
            let law = w.flow_stress();
            let back = law.strain_rate(law.sigma(e, t), t);
            prop_assert!((back / e - 1.0).abs() < 1e-9, "{}: {e} -> {back}", w.name());
        }
    }

    #[test]
    fn eta_finite_positive_bounded_for_every_input(e in any_input(), t in any_input()) {
        for w in workpieces() {
            let visc = w.plastic_viscosity();
            let r = *visc.regularization();
            let eta = visc.eta(e, t);
            prop_assert!(eta.is_finite() && eta > 0.0, "{}: eta({e}, {t}) = {eta}", w.name());
            prop_assert!(eta >= r.eta_min && eta <= r.eta_max, "{}: eta({e}, {t}) = {eta}", w.name());
            let s = visc.effective_stress(e, t);
            prop_assert!(s.is_nan() || s >= 0.0);
            // finite while 3 eta_max |epsdot| is representable
            if e.abs() < 1e290 {
                prop_assert!(s.is_finite());
            }
        }
    }

    #[test]
    fn eta_non_increasing_in_strain_rate_and_temperature(
        e in (1e-8f64.ln()..1e8f64.ln()).prop_map(f64::exp),
        ratio in 0.0f64..10.0,
        t in 1.0f64..2000.0,
        dt in 0.0f64..500.0,
    ) {
        for w in workpieces() {
            let visc = w.plastic_viscosity();
            prop_assert!(visc.eta(e * (1.0 + ratio), t) <= visc.eta(e, t));
            prop_assert!(visc.eta(e, t + dt) <= visc.eta(e, t));
        }
    }

    #[test]
    fn eta_depends_on_strain_rate_magnitude_only(e in any_input(), t in any_input()) {
        let visc = presets::a1100().plastic_viscosity();
        prop_assert_eq!(visc.eta(e, t).to_bits(), visc.eta(-e, t).to_bits());
    }

    #[test]
    fn heat_rates_agree_where_unclamped(e in epsdot_fitted(), t in 573.0f64..888.0) {
        let visc = presets::a1100().plastic_viscosity();
        let heat = materials::HeatGeneration::default();
        let eta = visc.eta(e, t);
        let r = visc.regularization();
        prop_assume!(eta < r.eta_max && eta > r.eta_min);
        let sigma = visc.flow_stress().sigma(e, t);
        let a = heat.rate(sigma, e);
        let b = heat.rate_from_viscosity(eta, e);
        prop_assert!((a / b - 1.0).abs() < 1e-12, "{a} vs {b}");
        prop_assert!((visc.effective_stress(e, t) / sigma - 1.0).abs() < 1e-12);
    }
}

#[test]
fn eta_at_named_extremes() {
    let a1100 = presets::a1100();
    let visc = a1100.plastic_viscosity();
    let r = *visc.regularization();
    let cases = [
        (0.0, 773.0),
        (-0.0, 773.0),
        (1e-300, 773.0),
        (1e300, 773.0),
        (f64::MAX, 773.0),
        (f64::INFINITY, 773.0),
        (10.0, r.t_cap),
        (10.0, 0.0),
        (10.0, 1e-300),
        (10.0, 1e6),
        (10.0, f64::INFINITY),
        (0.0, 0.0),
        (1e300, 1e6),
        (1e-300, 1e-300),
        (f64::NAN, 773.0),
        (10.0, f64::NAN),
    ];
    for (e, t) in cases {
        let eta = visc.eta(e, t);
        assert!(
            eta.is_finite() && eta >= r.eta_min && eta <= r.eta_max,
            "eta({e}, {t}) = {eta}"
        );
    }
    // documented specific behaviours
    assert_eq!(visc.eta(0.0, 773.0), visc.eta(r.strain_rate_floor, 773.0));
    assert_eq!(visc.eta(10.0, 1e6), visc.eta(10.0, r.t_cap));
    assert_eq!(visc.eta(10.0, 0.0), r.eta_max);
    assert_eq!(visc.eta(10.0, -300.0), r.eta_max);
    assert_eq!(visc.eta(f64::NAN, 773.0), r.eta_max);
    assert_eq!(visc.eta(10.0, f64::NAN), r.eta_max);
    assert_eq!(visc.eta(f64::INFINITY, 773.0), r.eta_min);
    assert_eq!(visc.eta(0.0, 293.0), r.eta_max);
    // at the cap the law is still the law (cap is not active at 10 1/s)
    let at_cap = visc.eta(10.0, r.t_cap);
    assert!((at_cap - a1100.flow_stress().sigma(10.0, r.t_cap) / 30.0).abs() < 1e-9 * at_cap);
}

/// A law that returns NaN everywhere (a broken user implementation) still
/// yields a finite viscosity.
#[test]
fn nan_flow_law_is_contained() {
    struct Broken;
    impl FlowStress for Broken {
        fn sigma(&self, _: f64, _: f64) -> f64 {
            f64::NAN
        }
    }
    let v = PlasticViscosity::with_defaults(Broken);
    assert_eq!(v.eta(1.0, 700.0), v.regularization().eta_max);
    // trait objects and references work too
    let boxed: Box<dyn FlowStress> = Box::new(*presets::a1100().flow_stress());
    let v = PlasticViscosity::with_defaults(boxed);
    let direct: SellarsTegart = *presets::a1100().flow_stress();
    assert_eq!(
        v.eta(10.0, 773.0),
        PlasticViscosity::with_defaults(&direct).eta(10.0, 773.0)
    );
    let dynv: &dyn ViscosityModel = &v;
    assert!(dynv.eta(10.0, 773.0) > 0.0);
}
