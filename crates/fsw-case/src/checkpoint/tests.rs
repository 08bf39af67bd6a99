use super::*;
use nalgebra::{Matrix2, Vector2};

fn sample() -> Checkpoint<2> {
    let mut sim = SimulationState::<2> {
        time: 0.25,
        steps: 7,
        ..Default::default()
    };
    for i in 0..3 {
        let x = i as f64;
        sim.particles.push(
            if i == 0 {
                ParticleKind::Wall
            } else {
                ParticleKind::Fluid
            },
            Vector2::new(x, -x),
            Vector2::new(0.1 * x, 1e-300),
        );
        sim.temperature.push(293.0 + x);
        sim.viscosity.push(1e6 / (x + 1.0));
        sim.strain_rate.push(x);
        sim.velocity_gradient.push(Matrix2::new(1.0, 2.0, 3.0, x));
        sim.neighbor_reference.push(Vector2::new(x + 0.5, 0.0));
    }
    sim.totals.plastic_heat = 12.5;
    sim.viscous_warm_start = vec![0.5, -1.25, 3.0, 1e-300, 7.0, f64::MIN_POSITIVE];
    sim.contact_state = vec![1.0, 0.25, 0.0];
    sim.heat_split.generated = 4.5;
    sim.heat_split.backing = -1e-300;
    Checkpoint {
        sim,
        driver: DriverState {
            total_steps: 20,
            half_sums: [1.0, 2.0, f64::MIN_POSITIVE, 0.5],
            half_count: 3,
            iterations: (40, 11),
            last_peak: 300.0,
            last_max_speed: f64::NAN,
            wall_seconds: 1.5,
            series_rows: vec![vec![0.1, 2.0], vec![0.2, 3.0]],
            frames: vec![(0.0, "frame_000000.vtu".into())],
            probe_rows: vec![vec![0.0, 2.0, 293.0], vec![]],
            tracer_rows: vec![vec![0.1, 1e-3, 2e-3]],
        },
    }
}

#[test]
fn round_trips_bitwise() {
    let c = sample();
    let bytes = c.to_bytes(42);
    let back = Checkpoint::<2>::from_bytes(&bytes, 42, "c").unwrap();
    assert_eq!(back.to_bytes(42), bytes);
    assert_eq!(back.sim, c.sim);
    assert!(back.driver.last_max_speed.is_nan());
    assert_eq!(back.driver.series_rows, c.driver.series_rows);
    assert_eq!(back.driver.probe_rows, c.driver.probe_rows);
    assert_eq!(back.driver.tracer_rows, c.driver.tracer_rows);
}

#[test]
fn refuses_other_scenes_versions_and_damage() {
    let bytes = sample().to_bytes(42);
    let e = Checkpoint::<2>::from_bytes(&bytes, 43, "c").unwrap_err();
    assert!(matches!(e, CheckpointError::SceneMismatch { .. }), "{e}");
    let e = Checkpoint::<3>::from_bytes(&bytes, 42, "c").unwrap_err();
    assert!(matches!(e, CheckpointError::SceneMismatch { .. }), "{e}");
    let e = Checkpoint::<2>::from_bytes(&bytes[..bytes.len() - 20], 42, "c").unwrap_err();
    assert!(matches!(e, CheckpointError::Corrupt { .. }), "{e}");
    let mut flipped = bytes.clone();
    flipped[100] ^= 1;
    let e = Checkpoint::<2>::from_bytes(&flipped, 42, "c").unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");
    let mut old = bytes.clone();
    old[8] = 99;
    let e = Checkpoint::<2>::from_bytes(&old, 42, "c").unwrap_err();
    assert!(matches!(e, CheckpointError::Version { .. }), "{e}");
    let e = Checkpoint::<2>::from_bytes(b"[plate]\nlength_mm = 1\n", 42, "c").unwrap_err();
    assert!(e.to_string().contains("not an mps-fsw checkpoint"), "{e}");
}
