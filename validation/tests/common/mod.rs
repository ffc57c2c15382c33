//! Shared fixtures of the validation tests.

use krossa_validation::BrazilianConfig;

/// The 72-element disc (rings 2, layers 1) with a weak bond (σ̄ = 1 MPa, C = 5 MPa),
/// platens at 1 m/s, at most 5 mm of approach: it fails early and splits.
pub fn tiny_weak_disc() -> BrazilianConfig {
    let mut cfg = BrazilianConfig {
        rings: 2,
        layers: 1,
        platen_speed_m_s: 1.0,
        max_approach_m: 5e-3,
        ..Default::default()
    };
    cfg.bond.normal_strength_pa = 1.0e6;
    cfg.bond.cohesion_pa = 5.0e6;
    cfg
}
