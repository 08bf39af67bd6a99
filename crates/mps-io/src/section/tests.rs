use super::*;

#[test]
fn colour_map_ends() {
    assert_eq!(inferno(0.0), RGBColor(0, 0, 4));
    assert_eq!(inferno(1.0), RGBColor(252, 255, 164));
    assert_eq!(inferno(f64::NAN), inferno(0.0));
    assert_eq!(inferno(7.0), inferno(1.0));
}

#[test]
fn renders_a_slab_and_rejects_bad_input() {
    let l0 = 0.5e-3;
    let mut pos = Vec::new();
    for k in 0..12 {
        for j in 0..3 {
            for i in 0..40 {
                pos.push(Vector3::new(i as f64 * l0, j as f64 * l0, k as f64 * l0));
            }
        }
    }
    let t: Vec<f64> = pos.iter().map(|p| 293.0 + 1e5 * p.x).collect();
    let v: Vec<Vector3<f64>> = pos.iter().map(|p| Vector3::new(-p.z, 0.0, p.x)).collect();
    let dir = std::env::temp_dir().join(format!("fsw-section-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.png");
    let plane = SectionPlane {
        y0: l0,
        half_width: 0.5 * l0,
        spacing: l0,
        fill: SectionFill::Squares,
    };
    let img = SectionImage {
        title: "test",
        positions: &pos,
        values: &t,
        label: "T (K)",
        range: None,
        velocities: Some(&v),
        arrow_every: 3,
        include: None,
        axis_labels: ["x (mm)", "z (mm)"],
        colours: ColourMap::Inferno,
    };
    render_section(&path, &img, &plane).unwrap();
    let sides: Vec<f64> = pos.iter().map(|p| (p.x > 10.0 * l0) as u8 as f64).collect();
    let cats = [
        (RGBColor(200, 40, 40), "advancing"),
        (RGBColor(40, 80, 200), "retreating"),
    ];
    let cat = SectionImage {
        values: &sides,
        range: Some((0.0, 1.0)),
        velocities: None,
        colours: ColourMap::Categories(&cats),
        ..img
    };
    render_section(&dir.join("c.png"), &cat, &plane).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let far = SectionPlane { y0: 1.0, ..plane };
    assert!(matches!(
        render_section(&path, &img, &far),
        Err(OutputError::NoData(_))
    ));
    let short = SectionImage {
        values: &t[..3],
        ..img
    };
    assert!(matches!(
        render_section(&path, &short, &plane),
        Err(OutputError::LengthMismatch { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A lattice turned about the vertical axis by 30 degrees and tilted by 3 degrees (a
/// stirred zone's particles) leaves no white sample; a block of nine missing particles
/// does, and only there.
#[test]
fn nearest_particle_samples_show_true_holes_only() {
    let l0 = 0.5e-3;
    let (a, t) = (30f64.to_radians(), 3f64.to_radians());
    let turn = |p: Vector3<f64>| {
        let q = Vector3::new(
            a.cos() * p.x - a.sin() * p.y,
            a.sin() * p.x + a.cos() * p.y,
            p.z,
        );
        Vector3::new(
            q.x,
            t.cos() * q.y - t.sin() * q.z,
            t.sin() * q.y + t.cos() * q.z,
        )
    };
    let mut pos = Vec::new();
    let mut holed = Vec::new();
    for k in -15i32..15 {
        for j in -15i32..15 {
            for i in -15i32..15 {
                let p = turn(Vector3::new(i as f64, j as f64, k as f64) * l0);
                pos.push(p);
                // A 3 x 3 x 3 block around the origin is missing from the second cloud.
                if !(i.abs() <= 1 && j.abs() <= 1 && k.abs() <= 1) {
                    holed.push(p);
                }
            }
        }
    }
    let plane = SectionPlane::lattice_layer(0.25e-3, l0);
    let plane = SectionPlane { y0: 0.0, ..plane };
    let frame = (-4e-3, 4e-3, -4e-3, 4e-3);
    let full = SectionSamples::nearest(&pos, None, &plane, frame);
    assert_eq!(full.nx * full.nz, full.nearest.len());
    assert_eq!(full.nearest.iter().filter(|n| n.is_none()).count(), 0);
    let s = SectionSamples::nearest(&holed, None, &plane, frame);
    let white: Vec<(f64, f64)> = s
        .nearest
        .iter()
        .enumerate()
        .filter(|(_, n)| n.is_none())
        .map(|(k, _)| {
            let (kx, kz) = ((k % s.nx) as f64 + 0.5, (k / s.nx) as f64 + 0.5);
            (s.origin.0 + kx * s.step, s.origin.1 + kz * s.step)
        })
        .collect();
    assert!(!white.is_empty());
    assert!(
        white.iter().all(|(x, z)| x.hypot(*z) < 2.0 * l0),
        "{white:?}"
    );
    // An excluded particle nearest to a sample leaves it white too.
    let none = vec![false; pos.len()];
    let s = SectionSamples::nearest(&pos, Some(&none), &plane, frame);
    assert!(s.nearest.iter().all(|n| n.is_none()));
}
