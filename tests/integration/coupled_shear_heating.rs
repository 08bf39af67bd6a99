//! Issue 4's coupled check at reduced width: the A1100 layer sheared between plates, viscosity
//! from the Sellars-Tegart law at `(T, epsdot)`, heated by its own dissipation, reaches a state
//! where the dissipated power equals the heat conducted into the plates within 3 %.

#[path = "../../examples/coupled_shear_heating.rs"]
#[allow(dead_code)]
mod coupled;

#[test]
fn dissipation_balances_conduction_at_steady_state() {
    let out = coupled::run(6, 20, false).unwrap();
    assert!((out.ratio - 1.0).abs() <= 0.03, "ratio {}", out.ratio);
    // the layer heats up but stays far below the solidus (916 K) at this shear rate
    assert!(out.t_max > 300.0 && out.t_max < 700.0, "peak {}", out.t_max);
}
