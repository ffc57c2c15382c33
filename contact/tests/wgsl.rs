//! The WGSL twin of the contact laws parses and validates (naga, no GPU needed) in both
//! precisions, has the Rust laws' names, and its `ContactLaw` has the byte size the Rust
//! packers write. (Its values against the Rust laws on a device: `dem/tests/gpu.rs`,
//! `contact_law_matches_on_the_device`.)

mod wgsl_check;

use krossa_contact::{ContactLaw, ContactParams, LAW_WGSL, Material, law_wgsl_f64};

fn check(src: &str, caps: naga::valid::Capabilities, word: usize) {
    let shader = wgsl_check::validated(src, caps, "contact law");
    let law = ContactLaw::new(
        Material::default(),
        Material::default(),
        ContactParams::default(),
    )
    .unwrap();
    assert_eq!(
        shader.struct_size("ContactLaw"),
        word * law.to_wgsl_f64().len()
    );
    for f in [
        "hertz_normal",
        "damping_coefficient",
        "normal_force",
        "tangential_force",
        "contact_force_scaled",
        "velocity_at",
    ] {
        assert!(shader.has_function(f), "{f}");
    }
}

#[test]
fn contact_law_wgsl_validates_in_f32_and_f64() {
    check(LAW_WGSL, naga::valid::Capabilities::default(), 4);
    let f64_src = law_wgsl_f64();
    assert!(!f64_src.contains("f32"));
    check(&f64_src, naga::valid::Capabilities::FLOAT64, 8);
}
