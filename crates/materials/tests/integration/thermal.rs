//! Thermal properties: constants, tabulated interpolation, diffusivity.

use approx::assert_relative_eq;
use materials::{presets, ConstantThermal, PropertyTable, TabulatedThermal, ThermalProperties};
use proptest::prelude::*;

fn table() -> PropertyTable {
    PropertyTable::new(
        "k(T)",
        vec![293.0, 400.0, 600.0, 800.0, 900.0],
        vec![234.0, 240.0, 231.0, 218.0, 210.0],
    )
    .unwrap()
}

#[test]
fn exact_on_nodes() {
    let tab = table();
    for (&t, &v) in tab.temperatures().iter().zip(tab.values()) {
        assert_eq!(tab.eval(t), v, "node T = {t}");
    }
}

#[test]
fn midpoints_are_averages() {
    let tab = table();
    let (ts, vs) = (tab.temperatures(), tab.values());
    for i in 0..ts.len() - 1 {
        let tm = 0.5 * (ts[i] + ts[i + 1]);
        assert_relative_eq!(
            tab.eval(tm),
            0.5 * (vs[i] + vs[i + 1]),
            max_relative = 1e-15
        );
        // quarter points
        let tq = ts[i] + 0.25 * (ts[i + 1] - ts[i]);
        assert_relative_eq!(
            tab.eval(tq),
            0.75 * vs[i] + 0.25 * vs[i + 1],
            max_relative = 1e-15
        );
    }
}

#[test]
fn clamped_outside_and_nan_propagates() {
    let tab = table();
    assert_eq!(tab.eval(0.0), 234.0);
    assert_eq!(tab.eval(-1e300), 234.0);
    assert_eq!(tab.eval(f64::NEG_INFINITY), 234.0);
    assert_eq!(tab.eval(1e6), 210.0);
    assert_eq!(tab.eval(f64::INFINITY), 210.0);
    assert!(tab.eval(f64::NAN).is_nan());
}

proptest! {
    #[test]
    fn interpolant_stays_within_neighbouring_values(t in 250.0f64..950.0) {
        let tab = table();
        let v = tab.eval(t);
        let (ts, vs) = (tab.temperatures(), tab.values());
        let (lo, hi) = if t <= ts[0] {
            (vs[0], vs[0])
        } else if t >= ts[ts.len() - 1] {
            (vs[ts.len() - 1], vs[ts.len() - 1])
        } else {
            let i = ts.iter().rposition(|&x| x <= t).unwrap();
            (vs[i].min(vs[i + 1]), vs[i].max(vs[i + 1]))
        };
        prop_assert!(v >= lo && v <= hi, "T = {t}: {v} not in [{lo}, {hi}]");
    }
}

#[test]
fn constant_properties_and_diffusivity() {
    let th = ConstantThermal::new(2710.0, 234.0, 900.0).unwrap();
    for t in [0.0, 293.0, 900.0, f64::NAN] {
        assert_eq!(th.density(t), 2710.0);
        assert_eq!(th.conductivity(t), 234.0);
        assert_eq!(th.specific_heat(t), 900.0);
    }
    assert_relative_eq!(th.volumetric_heat_capacity(300.0), 2710.0 * 900.0);
    assert_relative_eq!(
        th.diffusivity(300.0),
        234.0 / (2710.0 * 900.0),
        max_relative = 1e-15
    );
    // A1100 diffusivity ~ 9.6e-5 m^2/s; docs/thermal.md: alpha dt / l0^2 ~ 0.04 at dt 1e-4 s, l0 0.5 mm
    let number = th.diffusivity(300.0) * 1e-4 / (0.5e-3f64 * 0.5e-3);
    assert!((number - 0.0384).abs() < 1e-3, "{number}");
}

#[test]
fn tabulated_thermal_interpolates_each_property() {
    let th = TabulatedThermal::from_columns(
        vec![300.0, 700.0],
        vec![2700.0, 2620.0],
        vec![237.0, 220.0],
        vec![900.0, 1100.0],
    )
    .unwrap();
    assert_eq!(th.density(300.0), 2700.0);
    assert_relative_eq!(th.density(500.0), 2660.0, max_relative = 1e-15);
    assert_relative_eq!(th.conductivity(500.0), 228.5, max_relative = 1e-15);
    assert_relative_eq!(th.specific_heat(500.0), 1000.0, max_relative = 1e-15);
    assert_relative_eq!(
        th.diffusivity(500.0),
        228.5 / (2660.0 * 1000.0),
        max_relative = 1e-14
    );
    assert_eq!(th.specific_heat(1e4), 1100.0);
    assert_eq!(th.density_table().values(), &[2700.0, 2620.0]);
    assert_eq!(th.conductivity_table().temperatures(), &[300.0, 700.0]);
    assert_eq!(th.specific_heat_table().values(), &[900.0, 1100.0]);
    // independent nodes per property
    let th2 = TabulatedThermal::new(
        PropertyTable::new("rho", vec![300.0], vec![2700.0]).unwrap(),
        PropertyTable::new("k", vec![300.0, 500.0, 900.0], vec![1.0, 2.0, 4.0]).unwrap(),
        PropertyTable::new("cp", vec![100.0, 1000.0], vec![1.0, 10.0]).unwrap(),
    );
    assert_eq!(th2.conductivity(700.0), 3.0);
    assert_relative_eq!(th2.specific_heat(550.0), 5.5, max_relative = 1e-15);
}

#[test]
fn presets_thermal_values() {
    let cases = [
        (*presets::a1100().thermal(), 2710.0, 234.0, 900.0),
        (*presets::aa6061().thermal(), 2700.0, 167.0, 896.0),
        (*presets::aa7075().thermal(), 2810.0, 130.0, 960.0),
        (*presets::paper_tool().thermal(), 2710.0, 24.0, 460.0),
    ];
    for (th, rho, k, cp) in cases {
        assert_eq!(
            (
                th.density(300.0),
                th.conductivity(300.0),
                th.specific_heat(300.0)
            ),
            (rho, k, cp)
        );
    }
    assert_eq!(presets::a1100().solidus(), 916.0);
    assert_eq!(presets::aa6061().solidus(), 855.0);
    assert_eq!(presets::aa7075().solidus(), 750.0);
    let a = presets::aa7075().plastic_viscosity();
    assert_relative_eq!(a.regularization().t_cap, 0.97 * 750.0);
}
