use super::*;

const QUICK: &str = include_str!("../../../../scenes/quick.toml");

#[test]
fn set_arguments_parse_and_bad_ones_are_refused() {
    let (k, v) = parse_set("tool.rotation_rpm=300,500,700").unwrap();
    assert_eq!(k, "tool.rotation_rpm");
    assert_eq!(v, ["300", "500", "700"]);
    for bad in [
        "tool.rotation_rpm",
        "=1,2",
        "tool..x=1",
        "tool.rotation_rpm=1,,2",
    ] {
        assert!(parse_set(bad).is_err(), "{bad}");
    }
}

#[test]
fn points_set_the_key_and_refusals_name_it() {
    let values = ["300".to_string(), "700".to_string()];
    let s = build_sweep(QUICK, "quick.toml", "tool.rotation_rpm", &values, None).unwrap();
    assert_eq!(s.points.len(), 2);
    assert_eq!(s.points[0].dir_name, "rotation_rpm_300");
    assert!((s.points[1].scene.motion.revolutions_per_second - 700.0 / 60.0).abs() < 1e-12);
    // a new table is created (the slip ratio names the slip model)
    let slip = ["0.5".to_string()];
    let s = build_sweep(QUICK, "q", "contact.slip_ratio", &slip, None).unwrap();
    assert_eq!(
        s.points[0].scene.contact,
        crate::ContactModel::Slip { slip_ratio: 0.5 }
    );
    let e = build_sweep(QUICK, "q", "contact.slip_ratio", &["2".to_string()], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("contact.slip_ratio"), "{e}");
    // a value the scene refuses names the key
    let fast = ["50000".to_string()];
    let e = build_sweep(QUICK, "q", "tool.rotation_rpm", &fast, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tool.rotation_rpm = 50000") && e.contains("dt_s"),
        "{e}"
    );
    let e = build_sweep(QUICK, "q", "tool.rotation_rpm.x", &values, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a table"), "{e}");
    // strings need no quotes
    let cone = ["conical".to_string()];
    let s = build_sweep(
        &QUICK.replace("probe_tip_diameter_mm = 4.0", "probe_tip_diameter_mm = 3.0"),
        "q",
        "tool.probe",
        &cone,
        None,
    )
    .unwrap();
    assert_eq!(s.points[0].number, None);
}

#[test]
fn the_power_exponent_is_fitted() {
    let pts: Vec<(f64, f64)> = [300.0, 500.0, 700.0]
        .iter()
        .map(|&w: &f64| (w, 3.0 * w.powf(0.75)))
        .collect();
    assert!((loglog_slope(&pts) - 0.75).abs() < 1e-12);
    assert!(loglog_slope(&pts[..1]).is_nan());
}
