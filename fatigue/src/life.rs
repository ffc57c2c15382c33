//! Life assessment of a counted record and the EN 1993-1-9 direct + shear interaction check.

use serde::Serializer;

use crate::ec3::{Ec3Curve, N_C, StressKind};
use crate::error::FatigueError;
use crate::rainflow::Cycle;

/// One year of continuous operation, 365.25 days, in seconds.
pub const SECONDS_PER_YEAR: f64 = 365.25 * 86400.0;

/// Serialise non-finite floats (an infinite life) as `null` in every serde format.
fn finite_or_null<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() {
        serializer.serialize_f64(*value)
    } else {
        serializer.serialize_none()
    }
}

/// Damage and life of a counted stress record on a design curve.
///
/// **Invariant:** `damage_operating = damage_record · operating_seconds / record_seconds` and
/// `life_years = record_seconds / damage_record / SECONDS_PER_YEAR`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LifeAssessment {
    /// Miner damage of the record itself.
    pub damage_record: f64,
    /// Miner damage extrapolated to the operating time.
    pub damage_operating: f64,
    /// Time to D = 1 in years of continuous operation; `f64::INFINITY` when the record does no
    /// damage, serialised as `null`.
    #[serde(serialize_with = "finite_or_null")]
    pub life_years: f64,
    /// Damage-equivalent range Δσ_E,2 (Pa, without γ_Ff) at 2·10⁶ cycles of the spectrum
    /// extrapolated to the operating time (see [`Ec3Curve::equivalent_range_pa`]), so that
    /// (γ_Ff Δσ_E,2 / Δσ_C,d)^m = `damage_operating`.
    pub equivalent_range_2e6_pa: f64,
    /// Length of the record in s.
    pub record_seconds: f64,
    /// Operating time extrapolated to, in s.
    pub operating_seconds: f64,
    /// Largest counted range in Pa (0 with no cycles).
    pub max_range_pa: f64,
    /// Number of cycles in the record (half cycles count 0.5).
    pub cycle_count: f64,
}

/// Assess a record's cycles on `curve`: Miner damage of the record, extrapolated linearly to
/// `operating_seconds`, life in years and Δσ_E,2 of the operating spectrum.
///
/// # Errors
/// [`FatigueError::InvalidDuration`] unless `record_seconds` is finite and > 0 and
/// `operating_seconds` finite and ≥ 0.
pub fn assess(
    cycles: &[Cycle],
    curve: &Ec3Curve,
    record_seconds: f64,
    operating_seconds: f64,
) -> Result<LifeAssessment, FatigueError> {
    if !(record_seconds.is_finite() && record_seconds > 0.0) {
        return Err(FatigueError::InvalidDuration {
            name: "record_seconds",
            value: record_seconds,
            requirement: "> 0",
        });
    }
    if !(operating_seconds.is_finite() && operating_seconds >= 0.0) {
        return Err(FatigueError::InvalidDuration {
            name: "operating_seconds",
            value: operating_seconds,
            requirement: ">= 0",
        });
    }
    let damage_record = curve.damage(cycles);
    let damage_operating = damage_record * (operating_seconds / record_seconds);
    let life_years = if damage_record > 0.0 {
        record_seconds / damage_record / SECONDS_PER_YEAR
    } else {
        f64::INFINITY
    };
    Ok(LifeAssessment {
        damage_record,
        damage_operating,
        life_years,
        equivalent_range_2e6_pa: curve.equivalent_range_for_damage_pa(damage_operating, N_C),
        record_seconds,
        operating_seconds,
        max_range_pa: cycles.iter().map(|c| c.range).fold(0.0, f64::max),
        cycle_count: cycles.iter().map(|c| c.count).sum(),
    })
}

/// Result of the EN 1993-1-9 interaction check (8.3) of direct and shear stress ranges.
///
/// **Invariant:** `utilisation = direct_term + shear_term`, `passes == (utilisation <= 1)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct InteractionCheck {
    /// γ_Ff Δσ_E,2 / (Δσ_C/γ_Mf), the direct-stress check (8.2).
    pub direct_ratio: f64,
    /// γ_Ff Δτ_E,2 / (Δτ_C/γ_Mf), the shear-stress check (8.2).
    pub shear_ratio: f64,
    /// `direct_ratio`³.
    pub direct_term: f64,
    /// `shear_ratio`⁵.
    pub shear_term: f64,
    /// `direct_term + shear_term`, the left-hand side of (8.3).
    pub utilisation: f64,
    /// Whether (8.3) holds (which implies both (8.2) checks hold).
    pub passes: bool,
}

/// EN 1993-1-9 (8.3): (γ_Ff Δσ_E,2/(Δσ_C/γ_Mf))³ + (γ_Ff Δτ_E,2/(Δτ_C/γ_Mf))⁵ ≤ 1, each term
/// with the partial factors (and k_s) of its own curve. The equivalent ranges at 2·10⁶ cycles
/// are in Pa, e.g. from [`Ec3Curve::equivalent_range_pa`] of the design-life spectra; with
/// those, the two terms are exactly the Miner damages of the two spectra.
///
/// # Errors
/// [`FatigueError::WrongStressKind`] if `direct_curve` is not a direct or `shear_curve` not a
/// shear curve; [`FatigueError::InvalidArgument`] for a range that is not finite and ≥ 0.
pub fn interaction_check(
    direct_curve: &Ec3Curve,
    direct_equivalent_range_pa: f64,
    shear_curve: &Ec3Curve,
    shear_equivalent_range_pa: f64,
) -> Result<InteractionCheck, FatigueError> {
    for (curve, expected) in [
        (direct_curve, StressKind::Direct),
        (shear_curve, StressKind::Shear),
    ] {
        let found = curve.category().kind();
        if found != expected {
            return Err(FatigueError::WrongStressKind { expected, found });
        }
    }
    for (name, value) in [
        ("direct_equivalent_range_pa", direct_equivalent_range_pa),
        ("shear_equivalent_range_pa", shear_equivalent_range_pa),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(FatigueError::InvalidArgument {
                name,
                value,
                requirement: ">= 0",
            });
        }
    }
    let direct_ratio =
        direct_curve.gamma_ff() * direct_equivalent_range_pa / direct_curve.delta_c_pa();
    let shear_ratio = shear_curve.gamma_ff() * shear_equivalent_range_pa / shear_curve.delta_c_pa();
    let direct_term = direct_ratio.powi(3);
    let shear_term = shear_ratio.powi(5);
    let utilisation = direct_term + shear_term;
    Ok(InteractionCheck {
        direct_ratio,
        shear_ratio,
        direct_term,
        shear_term,
        utilisation,
        passes: utilisation <= 1.0,
    })
}
