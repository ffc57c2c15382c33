//! Bond material parameters (the configuration a user writes) and the derived per-area
//! constants of the node-spring law (what a force kernel reads).

use serde::{Deserialize, Serialize};

use crate::error::{FractureError, Result};

/// Default ρ of [`BondMaterial::min_softening_ratio`].
pub const MIN_SOFTENING_RATIO_DEFAULT: f64 = 1.0;

/// Material parameters of the face bonds, SI units, keys as in a scenario file.
///
/// Missing keys take the paper's Table 1 value ([`BondMaterial::paper_table1`]), except β
/// ([`DEFAULT_DAMPING_BETA_S`]); unknown
/// keys are an error (a misspelt key must not silently fall back to a default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondMaterial {
    /// Tensile strength σ̄ (tension cut-off of the onset criterion), Pa.
    pub normal_strength_pa: f64,
    /// Internal cohesion C of the Mohr-Coulomb onset line, Pa.
    pub cohesion_pa: f64,
    /// Internal friction coefficient μ_b of the onset line (dimensionless).
    pub internal_friction: f64,
    /// Mode I (opening) fracture toughness G_Ic, J/m².
    pub g_ic_j_m2: f64,
    /// Mode II (shear) fracture toughness G_IIc, J/m².
    pub g_iic_j_m2: f64,
    /// Benzeggagh-Kenane exponent η (dimensionless).
    pub bk_eta: f64,
    /// Stiffness-proportional damping coefficient β, s.
    pub damping_beta_s: f64,
    /// Bond Young's modulus E_b, Pa; normal stiffness per area K_n = E_b / (2 r_d).
    pub bond_modulus_pa: f64,
    /// K_s / K_n (dimensionless).
    pub shear_stiffness_ratio: f64,
    /// Damage at which a node spring breaks, in (0, 1].
    pub d_break: f64,
    /// ρ ≥ 1: the smallest softening length δ_f/δ_0 a spring may have. A spring reaches
    /// onset, at the latest, when its elastic energy per area reaches G_c/ρ (the energy
    /// cap that replaces snap-back; see the law's docs): it never stores more than it may
    /// dissipate.
    pub min_softening_ratio: f64,
    /// Whether a face that breaks closed keeps pushing through its springs until it opens
    /// (the law's *Closed cracks*; default `true`). `false` hands every broken face to the
    /// contact law at once, as before: the paper's crusher scenarios keep that (at their
    /// scaled stiffness the delayed hand-over ejected elements from the chamber).
    pub closed_cracks: bool,
}

/// Default bond damping β of [`BondMaterial::default`], s (Table 1's 1e-5 otherwise).
///
/// The paper lists β = 1e-5 with no unit; read in seconds (f_d = β K A v, PHYSICS.md) it
/// overdamps the elements' highest modes (ξ = βω/2 ≈ 9 on the default Brazilian disc) and
/// makes the Brazilian strength depend on the platen speed with no affordable speed at
/// which it settles: two-speed speed studies of the default disc gave 5.9 % at β = 1e-5 s
/// against 1.55 % at 3e-6 s (1 to ¼ m/s, failure pass at ⅛), while at 1e-6 s the disc
/// shatters after its failure (2614 fragments, unsplit). 3e-6 s (ξ ≈ 2.7 at the highest
/// modes) is the one of the three measured values that both converges and splits. The
/// paper's crusher scenarios keep Table 1's value explicitly.
pub const DEFAULT_DAMPING_BETA_S: f64 = 3.0e-6;

impl Default for BondMaterial {
    /// Table 1 ([`BondMaterial::paper_table1`]) with β = [`DEFAULT_DAMPING_BETA_S`]: what
    /// missing keys of a `[bond]` table take.
    fn default() -> Self {
        Self {
            damping_beta_s: DEFAULT_DAMPING_BETA_S,
            ..Self::paper_table1()
        }
    }
}

impl BondMaterial {
    /// The paper's Table 1: σ̄ = 6 MPa, C = 30 MPa, μ_b = 0.3, G_Ic = 200 J/m²,
    /// G_IIc = 865 J/m², β = 1e-5 s, E_b = 0.26 GPa; η = 2, K_s/K_n = 1 and D_break = 0.99
    /// (not given by the paper: PHYSICS.md defaults); ρ = [`MIN_SOFTENING_RATIO_DEFAULT`].
    pub fn paper_table1() -> Self {
        Self {
            normal_strength_pa: 6.0e6,
            cohesion_pa: 30.0e6,
            internal_friction: 0.3,
            g_ic_j_m2: 200.0,
            g_iic_j_m2: 865.0,
            bk_eta: 2.0,
            damping_beta_s: 1.0e-5,
            bond_modulus_pa: 0.26e9,
            shear_stiffness_ratio: 1.0,
            d_break: 0.99,
            min_softening_ratio: MIN_SOFTENING_RATIO_DEFAULT,
            closed_cracks: true,
        }
    }

    /// Checks every parameter; the error names the first offending key.
    ///
    /// Strengths, toughnesses, the modulus, the stiffness ratio and η must be finite and
    /// positive (a zero strength or toughness has no fracture process to model); μ_b and
    /// β finite and non-negative; D_break in (0, 1].
    pub fn validate(&self) -> Result<()> {
        let positive: [(&'static str, f64); 7] = [
            ("normal_strength_pa", self.normal_strength_pa),
            ("cohesion_pa", self.cohesion_pa),
            ("g_ic_j_m2", self.g_ic_j_m2),
            ("g_iic_j_m2", self.g_iic_j_m2),
            ("bk_eta", self.bk_eta),
            ("bond_modulus_pa", self.bond_modulus_pa),
            ("shear_stiffness_ratio", self.shear_stiffness_ratio),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(FractureError::InvalidParameter {
                    key,
                    value,
                    expected: "a finite value > 0",
                });
            }
        }
        for (key, value) in [
            ("internal_friction", self.internal_friction),
            ("damping_beta_s", self.damping_beta_s),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FractureError::InvalidParameter {
                    key,
                    value,
                    expected: "a finite value >= 0",
                });
            }
        }
        if !(self.min_softening_ratio >= 1.0 && self.min_softening_ratio <= 100.0) {
            return Err(FractureError::InvalidParameter {
                key: "min_softening_ratio",
                value: self.min_softening_ratio,
                expected: "a value in [1, 100] (δ_f/δ_0: 1 lets a spring store all of G_c)",
            });
        }
        if !(self.d_break > 0.0 && self.d_break <= 1.0) {
            return Err(FractureError::InvalidParameter {
                key: "d_break",
                value: self.d_break,
                expected: "a value in (0, 1]",
            });
        }
        Ok(())
    }

    /// The derived per-area law for elements of dilation radius `dilation_radius_m`
    /// (core gap L_b = 2 r_d, K_n = E_b / L_b, K_s = ratio · K_n). Validates first.
    pub fn spring_law(&self, dilation_radius_m: f64) -> Result<SpringLaw> {
        self.validate()?;
        if !(dilation_radius_m.is_finite() && dilation_radius_m > 0.0) {
            return Err(FractureError::InvalidParameter {
                key: "dilation_radius_m",
                value: dilation_radius_m,
                expected: "a finite value > 0 (the core gap 2 r_d sets the bond stiffness)",
            });
        }
        let k_n = self.bond_modulus_pa / (2.0 * dilation_radius_m);
        Ok(SpringLaw {
            k_n_pa_m: k_n,
            k_s_pa_m: self.shear_stiffness_ratio * k_n,
            normal_strength_pa: self.normal_strength_pa,
            cohesion_pa: self.cohesion_pa,
            internal_friction: self.internal_friction,
            g_ic_j_m2: self.g_ic_j_m2,
            g_iic_j_m2: self.g_iic_j_m2,
            bk_eta: self.bk_eta,
            damping_beta_s: self.damping_beta_s,
            d_break: self.d_break,
            min_softening_ratio: self.min_softening_ratio,
            closed_cracks: self.closed_cracks,
        })
    }
}

/// Derived constants of the node-spring law, per unit area (multiply forces by A_i).
///
/// Plain `f64` fields so that the WGSL twin can hold the same record (as `f32`) in a
/// uniform buffer. Build it with [`BondMaterial::spring_law`], which validates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpringLaw {
    /// Normal stiffness per area K_n = E_b / (2 r_d), Pa/m.
    pub k_n_pa_m: f64,
    /// Shear stiffness per area K_s, Pa/m.
    pub k_s_pa_m: f64,
    /// Tension cut-off σ̄, Pa.
    pub normal_strength_pa: f64,
    /// Cohesion C, Pa.
    pub cohesion_pa: f64,
    /// Internal friction μ_b.
    pub internal_friction: f64,
    /// G_Ic, J/m².
    pub g_ic_j_m2: f64,
    /// G_IIc, J/m².
    pub g_iic_j_m2: f64,
    /// B-K exponent η.
    pub bk_eta: f64,
    /// Damping β, s.
    pub damping_beta_s: f64,
    /// Break threshold D_break.
    pub d_break: f64,
    /// Smallest softening length ratio δ_f/δ_0 (the energy cap), ≥ 1.
    pub min_softening_ratio: f64,
    /// Broken springs of a closed face push until it is released ([`BondMaterial`]).
    #[serde(default = "closed_cracks_default")]
    pub closed_cracks: bool,
}

fn closed_cracks_default() -> bool {
    true
}

impl SpringLaw {
    /// The larger of K_n and K_s, Pa/m: times A_i, the stiffest a node spring gets (for
    /// the stable time step).
    pub fn max_stiffness_pa_m(&self) -> f64 {
        self.k_n_pa_m.max(self.k_s_pa_m)
    }

    /// The record as the WGSL `SpringLaw` struct of `law.wgsl` (12 × f32, 48 bytes, field
    /// order as here, `closed_cracks` as 1 or 0 last).
    pub fn to_wgsl_f32(&self) -> [f32; 12] {
        self.to_wgsl_f64().map(|x| x as f32)
    }

    /// The law as the `SpringLaw` struct of [`crate::law_wgsl_f64`] (12 f64: the same
    /// fields and order as [`Self::to_wgsl_f32`]).
    pub fn to_wgsl_f64(&self) -> [f64; 12] {
        [
            self.k_n_pa_m,
            self.k_s_pa_m,
            self.normal_strength_pa,
            self.cohesion_pa,
            self.internal_friction,
            self.g_ic_j_m2,
            self.g_iic_j_m2,
            self.bk_eta,
            self.damping_beta_s,
            self.d_break,
            self.min_softening_ratio,
            f64::from(u8::from(self.closed_cracks)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each bad value is reported under its own key.
    #[test]
    fn bad_parameters_name_their_key() {
        type Spoil = fn(&mut BondMaterial);
        let cases: [(&str, Spoil); 9] = [
            ("normal_strength_pa", |m| m.normal_strength_pa = -1.0),
            ("cohesion_pa", |m| m.cohesion_pa = -3.0e7),
            ("g_ic_j_m2", |m| m.g_ic_j_m2 = -200.0),
            ("g_iic_j_m2", |m| m.g_iic_j_m2 = f64::NAN),
            ("d_break", |m| m.d_break = 0.0),
            ("d_break", |m| m.d_break = 1.5),
            ("internal_friction", |m| m.internal_friction = -0.1),
            ("damping_beta_s", |m| m.damping_beta_s = -1e-5),
            ("bond_modulus_pa", |m| m.bond_modulus_pa = 0.0),
        ];
        for (key, spoil) in cases {
            let mut m = BondMaterial::paper_table1();
            spoil(&mut m);
            let err = m.validate().unwrap_err();
            assert!(
                matches!(err, FractureError::InvalidParameter { key: k, .. } if k == key),
                "{key}: {err}"
            );
            assert!(err.to_string().contains(key), "{err}");
        }
        assert!(BondMaterial::paper_table1().validate().is_ok());
        let mut edge = BondMaterial::paper_table1();
        edge.d_break = 1.0;
        assert!(edge.validate().is_ok());
        assert!(matches!(
            BondMaterial::paper_table1().spring_law(-1e-3),
            Err(FractureError::InvalidParameter {
                key: "dilation_radius_m",
                ..
            })
        ));
    }

    /// Table 1 with r_d = 0.5 mm: K_n = 0.26 GPa / 1 mm = 2.6e11 Pa/m.
    #[test]
    fn stiffness_from_core_gap() {
        let law = BondMaterial::paper_table1().spring_law(0.5e-3).unwrap();
        assert!((law.k_n_pa_m - 2.6e11).abs() < 1e-3);
        assert_eq!(law.k_s_pa_m, law.k_n_pa_m);
    }

    /// TOML: partial tables take Table 1 defaults (β: [`DEFAULT_DAMPING_BETA_S`]), unknown
    /// keys are rejected by name.
    #[test]
    fn toml_round_trip_and_unknown_keys() {
        let m: BondMaterial = toml::from_str("normal_strength_pa = 8.0e6\nd_break = 0.95").unwrap();
        assert_eq!(m.normal_strength_pa, 8.0e6);
        assert_eq!(m.d_break, 0.95);
        assert_eq!(m.cohesion_pa, 30.0e6);
        assert_eq!(m.damping_beta_s, DEFAULT_DAMPING_BETA_S);
        assert_eq!(BondMaterial::paper_table1().damping_beta_s, 1.0e-5);
        let err = toml::from_str::<BondMaterial>("normal_strength = 8.0e6").unwrap_err();
        assert!(err.to_string().contains("normal_strength"), "{err}");
        let text = toml::to_string(&BondMaterial::paper_table1()).unwrap();
        let back: BondMaterial = toml::from_str(&text).unwrap();
        assert_eq!(back, BondMaterial::paper_table1());
    }
}
