//! Plastic heat generation.

use approx::assert_relative_eq;
use materials::{plastic_heat, presets, FlowStress, HeatGeneration, DEFAULT_BETA};

#[test]
fn ninety_percent_of_plastic_work() {
    assert_eq!(DEFAULT_BETA, 0.9);
    let h = HeatGeneration::default();
    // 26.45 MPa at 10 1/s: 2.38e8 W/m^3
    let sigma = presets::a1100().flow_stress().sigma(10.0, 773.0);
    assert_relative_eq!(
        h.rate(sigma, 10.0),
        0.9 * sigma * 10.0,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        plastic_heat(26.4e6, 10.0, 0.9),
        2.376e8,
        max_relative = 1e-12
    );
    assert_eq!(
        plastic_heat(26.4e6, -10.0, 0.9),
        plastic_heat(26.4e6, 10.0, 0.9)
    );
    assert_eq!(h.rate(sigma, 0.0), 0.0);
    assert_eq!(HeatGeneration::new(0.5).unwrap().rate(2.0, 3.0), 3.0);
}

#[test]
fn viscous_form_matches_plastic_work() {
    let h = HeatGeneration::new(1.0).unwrap();
    // sigma = 3 eta epsdot => beta sigma epsdot = 3 beta eta epsdot^2
    assert_relative_eq!(h.rate_from_viscosity(2.0, 5.0), 150.0);
    assert_relative_eq!(
        h.rate_from_viscosity(2.0, 5.0),
        h.rate(3.0 * 2.0 * 5.0, 5.0)
    );
    // with a capped viscosity the viscous form is the consistent one
    let visc = presets::a1100().plastic_viscosity();
    let (e, t) = (1e-3, 293.0);
    let eta = materials::ViscosityModel::eta(&visc, e, t);
    assert_eq!(eta, visc.regularization().eta_max);
    assert_relative_eq!(
        h.rate_from_viscosity(eta, e),
        h.rate(visc.effective_stress(e, t), e),
        max_relative = 1e-15
    );
}
