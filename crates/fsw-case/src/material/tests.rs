use super::*;

fn parse(text: &str) -> Result<SceneMaterials, FswError> {
    #[derive(Deserialize)]
    struct T {
        material: Option<MaterialConfig>,
        tool_material: Option<ToolMaterialConfig>,
    }
    let t: T = toml::from_str(text).unwrap();
    resolve(t.material.as_ref(), t.tool_material.as_ref())
}

#[test]
fn presets_and_overrides_resolve() {
    let paper = SceneMaterials::paper();
    assert_eq!(paper.workpiece_name, "A1100");
    assert_eq!(paper.workpiece, {
        let a = materials::presets::a1100();
        Workpiece::new(
            "scene material",
            *a.flow_stress(),
            *a.thermal(),
            a.solidus(),
        )
        .unwrap()
    });
    let m = paper.fsw_materials(293.0);
    let old = FswMaterials::paper(293.0);
    assert_eq!(m.workpiece_thermal, old.workpiece_thermal);
    assert_eq!(m.tool_thermal, old.tool_thermal);
    assert_eq!(m.density, old.density);
    for (e, t) in [(1e-3, 293.0), (10.0, 700.0), (1e3, 880.0)] {
        assert_eq!(m.viscosity.eta(e, t), old.viscosity.eta(e, t));
    }
    let s = parse("[material]\npreset = \"AA6061\"\n").unwrap();
    assert!(s.is_temperature_dependent());
    assert_eq!(s.workpiece.solidus(), 855.0);
    assert!(s.describe().starts_with("AA6061"));
    let c = parse("[material]\npreset = \"AA6061\"\ntemperature_dependent = false\n").unwrap();
    assert!(!c.is_temperature_dependent());
    let o = parse("[material]\npreset = \"AA7075\"\nsolidus_k = 760.0\nname = \"7075-T6\"\n[tool_material]\npreset = \"H13\"\n").unwrap();
    assert_eq!(o.workpiece.solidus(), 760.0);
    assert_eq!(o.workpiece_name, "7075-T6");
    assert_eq!(o.tool_thermal.density(300.0), 7800.0);
    let explicit = "[material]\nalpha_per_mpa = 0.045\nln_a = 24.67\nn = 5.66\nq_j_per_mol = 158300.0\ndensity_kg_m3 = 2710.0\nconductivity_w_m_k = 234.0\nspecific_heat_j_kg_k = 900.0\nsolidus_k = 916.0\n";
    let e = parse(explicit).unwrap();
    assert_eq!(e.workpiece_name, "custom");
    assert_eq!(e.workpiece.flow_stress(), paper.workpiece.flow_stress());
}

#[test]
fn bad_materials_name_the_key() {
    let cases = [
        ("[material]\nalpha_per_mpa = 0.045\n", "material.ln_a"),
        ("[material]\npreset = \"A1100\"\nn = -1.0\n", "material.n"),
        (
            "[material]\npreset = \"A1100\"\nln_a = 1e300\n",
            "material.ln_a",
        ),
        (
            "[material]\npreset = \"A1100\"\ntemperature_dependent = true\n",
            "material.temperature_dependent",
        ),
        (
            "[material]\npreset = \"AA6061\"\nheat_fraction = 1.5\n",
            "material.heat_fraction",
        ),
        (
            "[material]\npreset = \"AA6061\"\nsolidus_k = 9000.0\n",
            "material.solidus_k",
        ),
        (
            "[tool_material]\nconductivity_w_m_k = 0.0\n",
            "tool_material.conductivity_w_m_k",
        ),
    ];
    for (text, key) in cases {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
}
