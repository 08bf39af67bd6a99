//! Every constructor rejects invalid parameters with a typed error whose
//! message names the parameter.

use materials::viscosity::Regularization;
use materials::{
    ConstantThermal, ConstantViscosity, HeatGeneration, MaterialError, PlasticViscosity,
    PropertyTable, SellarsTegart, TabulatedThermal, Workpiece,
};

const BAD_POSITIVE: [f64; 6] = [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

fn assert_names(err: &MaterialError, needle: &str) {
    let msg = err.to_string();
    assert!(
        msg.contains(needle),
        "message {msg:?} should name {needle:?}"
    );
}

fn is_bad_value(err: &MaterialError) -> bool {
    matches!(
        err,
        MaterialError::NotFinite { .. } | MaterialError::NotPositive { .. }
    )
}

#[test]
fn sellars_tegart_rejects_each_parameter() {
    let good = (4.5e-8, 5.2e10, 5.66, 158_300.0);
    for bad in BAD_POSITIVE {
        let cases = [
            (SellarsTegart::new(bad, good.1, good.2, good.3), "alpha"),
            (
                SellarsTegart::new(good.0, bad, good.2, good.3),
                "A (pre-exponential",
            ),
            (
                SellarsTegart::new(good.0, good.1, bad, good.3),
                "n (stress exponent",
            ),
            (
                SellarsTegart::new(good.0, good.1, good.2, bad),
                "Q (activation energy",
            ),
            (
                SellarsTegart::from_mpa(bad, 24.67, 5.66, 158_300.0),
                "alpha (stress multiplier, 1/MPa)",
            ),
            (
                SellarsTegart::with_ln_a(bad, 24.67, 5.66, 158_300.0),
                "alpha (stress multiplier, 1/Pa)",
            ),
        ];
        for (res, name) in cases {
            let err = res.expect_err(name);
            assert!(is_bad_value(&err), "{err:?}");
            assert_names(&err, name);
        }
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = SellarsTegart::with_ln_a(4.5e-8, bad, 5.66, 158_300.0).unwrap_err();
        assert!(matches!(err, MaterialError::NotFinite { .. }));
        assert_names(&err, "ln A");
    }
    // ln A may be negative or zero (A <= 1 1/s is legitimate)
    assert!(SellarsTegart::with_ln_a(4.5e-8, -3.0, 5.66, 158_300.0).is_ok());
    assert!(SellarsTegart::from_mpa(0.045, 0.0, 5.66, 158_300.0).is_ok());
}

#[test]
fn constant_viscosity_rejects_bad_eta() {
    for bad in BAD_POSITIVE {
        let err = ConstantViscosity::new(bad).unwrap_err();
        assert!(is_bad_value(&err));
        assert_names(&err, "eta");
    }
    assert_eq!(ConstantViscosity::new(2.5).unwrap().value(), 2.5);
}

#[test]
fn regularization_rejects_each_field_and_wrong_order() {
    let law = SellarsTegart::from_mpa(0.045, 24.67, 5.66, 158_300.0).unwrap();
    for bad in BAD_POSITIVE {
        let d = Regularization::default();
        let cases = [
            (
                Regularization {
                    strain_rate_floor: bad,
                    ..d
                },
                "strain_rate_floor",
            ),
            (Regularization { eta_min: bad, ..d }, "eta_min"),
            (Regularization { eta_max: bad, ..d }, "eta_max"),
            (Regularization { t_cap: bad, ..d }, "t_cap"),
        ];
        for (reg, name) in cases {
            let err = reg.validate().unwrap_err();
            assert!(is_bad_value(&err), "{err:?}");
            assert_names(&err, name);
            let err = PlasticViscosity::new(law, reg).unwrap_err();
            assert_names(&err, name);
        }
        let err = Regularization::near_solidus(bad).unwrap_err();
        assert_names(&err, "T_solidus");
    }
    let reg = Regularization {
        eta_min: 1e8,
        eta_max: 1e3,
        ..Regularization::default()
    };
    let err = reg.validate().unwrap_err();
    assert!(matches!(err, MaterialError::WrongOrder { .. }));
    assert_names(&err, "eta_min");
    assert_names(&err, "eta_max");
    let equal = Regularization {
        eta_min: 1e3,
        eta_max: 1e3,
        ..Regularization::default()
    };
    assert!(equal.validate().is_err());
    // defaults and near_solidus are valid
    assert!(Regularization::default().validate().is_ok());
    let r = Regularization::near_solidus(855.0).unwrap();
    assert!((r.t_cap - 0.97 * 855.0).abs() < 1e-12);
}

#[test]
fn heat_generation_rejects_beta_outside_unit_interval() {
    for bad in [
        -0.1,
        1.0 + 1e-12,
        2.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        let err = HeatGeneration::new(bad).unwrap_err();
        assert!(matches!(
            err,
            MaterialError::OutOfRange { .. } | MaterialError::NotFinite { .. }
        ));
        assert_names(&err, "beta");
    }
    assert_eq!(HeatGeneration::new(0.0).unwrap().beta(), 0.0);
    assert_eq!(HeatGeneration::new(1.0).unwrap().beta(), 1.0);
    assert_eq!(HeatGeneration::default().beta(), 0.9);
}

#[test]
fn constant_thermal_rejects_each_property() {
    for bad in BAD_POSITIVE {
        for (res, name) in [
            (ConstantThermal::new(bad, 1.0, 1.0), "rho"),
            (
                ConstantThermal::new(1.0, bad, 1.0),
                "k (thermal conductivity",
            ),
            (ConstantThermal::new(1.0, 1.0, bad), "c_p"),
        ] {
            let err = res.unwrap_err();
            assert!(is_bad_value(&err));
            assert_names(&err, name);
        }
    }
}

#[test]
fn property_table_rejects_malformed_tables() {
    let err = PropertyTable::new("k(T)", vec![], vec![]).unwrap_err();
    assert_eq!(err, MaterialError::EmptyTable { name: "k(T)" });
    assert_names(&err, "k(T)");

    let err = PropertyTable::new("k(T)", vec![300.0, 400.0], vec![1.0]).unwrap_err();
    assert_eq!(
        err,
        MaterialError::LengthMismatch {
            name: "k(T)",
            temperatures: 2,
            values: 1
        }
    );

    let err = PropertyTable::new("k(T)", vec![300.0, 500.0, 400.0], vec![1.0; 3]).unwrap_err();
    assert_eq!(
        err,
        MaterialError::NotIncreasing {
            name: "k(T)",
            index: 1,
            previous: 500.0,
            next: 400.0
        }
    );
    // duplicates are not strictly increasing
    let err = PropertyTable::new("k(T)", vec![300.0, 300.0], vec![1.0; 2]).unwrap_err();
    assert!(matches!(err, MaterialError::NotIncreasing { index: 0, .. }));

    for bad in BAD_POSITIVE {
        let err = PropertyTable::new("k(T)", vec![300.0, 400.0], vec![1.0, bad]).unwrap_err();
        assert!(
            matches!(
                err,
                MaterialError::InvalidTableEntry {
                    column: "value",
                    index: 1,
                    ..
                }
            ),
            "{err:?}"
        );
        let err = PropertyTable::new("k(T)", vec![bad, 400.0], vec![1.0, 1.0]).unwrap_err();
        assert!(
            matches!(
                err,
                MaterialError::InvalidTableEntry {
                    column: "temperature",
                    index: 0,
                    ..
                }
            ),
            "{err:?}"
        );
    }
    // one row is a constant
    let one = PropertyTable::new("k(T)", vec![300.0], vec![5.0]).unwrap();
    assert_eq!(one.eval(0.0), 5.0);
    assert_eq!(one.eval(1e6), 5.0);
}

#[test]
fn tabulated_thermal_names_the_failing_column() {
    let t = vec![300.0, 600.0];
    let err = TabulatedThermal::from_columns(
        t.clone(),
        vec![2700.0, 2650.0],
        vec![200.0],
        vec![900.0, 1000.0],
    )
    .unwrap_err();
    assert_names(&err, "k(T)");
    let err = TabulatedThermal::from_columns(
        t.clone(),
        vec![2700.0, -1.0],
        vec![200.0, 210.0],
        vec![900.0, 1000.0],
    )
    .unwrap_err();
    assert_names(&err, "rho(T)");
    let err = TabulatedThermal::from_columns(t, vec![2700.0, 2650.0], vec![200.0, 210.0], vec![])
        .unwrap_err();
    assert_names(&err, "c_p(T)");
}

#[test]
fn workpiece_rejects_bad_solidus() {
    let law = SellarsTegart::from_mpa(0.045, 24.67, 5.66, 158_300.0).unwrap();
    let th = ConstantThermal::new(2710.0, 234.0, 900.0).unwrap();
    for bad in BAD_POSITIVE {
        let err = Workpiece::new("x", law, th, bad).unwrap_err();
        assert_names(&err, "solidus");
    }
    assert!(Workpiece::new("x", law, th, 916.0).is_ok());
}
