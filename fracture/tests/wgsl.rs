//! The WGSL twin of the bond law parses and validates (naga, no GPU needed), its structs
//! have the byte layout the Rust packers write, and its entry points are the Rust names.

#[path = "../../contact/tests/wgsl_check/mod.rs"]
mod wgsl_check;

use krossa_fracture::{BondMaterial, LAW_WGSL, OnsetMode, SpringPhase, SpringState};

#[test]
fn law_wgsl_validates_and_matches_layouts() {
    let shader = wgsl_check::validated(LAW_WGSL, naga::valid::Capabilities::default(), "law.wgsl");
    let law = BondMaterial::paper_table1().spring_law(0.5e-3).unwrap();
    assert_eq!(shader.struct_size("SpringLaw"), 4 * law.to_wgsl_f32().len());
    assert_eq!(
        shader.struct_size("SpringState"),
        4 * SpringState::default().to_wgsl_words().len()
    );
    for f in [
        "node_spring_response",
        "bilinear_damage",
        "bk_toughness",
        "onset_reached",
        "energy_cap_reached",
    ] {
        assert!(shader.has_function(f), "{f}");
    }
    let s = SpringState {
        phase: SpringPhase::Softening,
        damage: 0.25,
        delta_0_m: 2.0e-5,
        delta_f_m: 6.0e-5,
        delta_max_m: 3.0e-5,
        traction_0_pa: 6.0e6,
        g_c_j_m2: 200.0,
        onset: OnsetMode::EnergyCap,
    };
    let back = SpringState::from_wgsl_words(s.to_wgsl_words());
    assert_eq!((back.phase, back.onset), (s.phase, s.onset));
    assert!((back.delta_f_m - s.delta_f_m).abs() < 1e-7 * s.delta_f_m);
}

/// The f64 variant (the GPU backend's) parses and validates with 64-bit floats, its
/// `SpringLaw` is the 12 f64 of `to_wgsl_f64` and its `SpringState` 64 bytes (u32 phase,
/// six f64, u32 onset: the layout `krossa-dem` packs), and no `f32` is left but the one
/// stated power.
#[test]
fn law_wgsl_f64_validates_and_matches_layouts() {
    let src = krossa_fracture::law_wgsl_f64();
    let shader = wgsl_check::validated(&src, naga::valid::Capabilities::FLOAT64, "f64 law");
    let law = BondMaterial::paper_table1().spring_law(0.5e-3).unwrap();
    assert_eq!(shader.struct_size("SpringLaw"), 8 * law.to_wgsl_f64().len());
    assert_eq!(shader.struct_size("SpringState"), 64);
    let f32_lines: Vec<&str> = src.lines().filter(|l| l.contains("f32")).collect();
    assert_eq!(f32_lines, ["    return f64(pow(f32(x), f32(y)));"]);
}
