//! EN 1993-1-9 fatigue strength curves (direct and shear stress), Miner damage and the
//! damage-equivalent stress range.

use std::fmt;
use std::str::FromStr;

use crate::error::FatigueError;
use crate::rainflow::Cycle;

/// Reference number of cycles of the detail category, N_C = 2·10⁶.
pub const N_C: f64 = 2.0e6;
/// Number of cycles at the constant-amplitude fatigue limit (direct stress), N_D = 5·10⁶.
pub const N_D: f64 = 5.0e6;
/// Number of cycles at the cut-off limit, N_L = 10⁸.
pub const N_L: f64 = 1.0e8;

/// The EN 1993-1-9 direct-stress detail categories Δσ_C in MPa (Figure 7.1).
pub const DIRECT_CATEGORIES_MPA: [u32; 14] =
    [160, 140, 125, 112, 100, 90, 80, 71, 63, 56, 50, 45, 40, 36];
/// The EN 1993-1-9 shear-stress detail categories Δτ_C in MPa (Figure 7.2).
pub const SHEAR_CATEGORIES_MPA: [u32; 2] = [100, 80];

const PA_PER_MPA: f64 = 1.0e6;

/// Direct (normal, Δσ) or shear (Δτ) stress.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StressKind {
    /// Direct stress Δσ: slopes m = 3 and m = 5, cut-off at 10⁸ cycles.
    Direct,
    /// Shear stress Δτ: single slope m = 5, cut-off at 10⁸ cycles.
    Shear,
}

impl fmt::Display for StressKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Direct => "direct",
            Self::Shear => "shear",
        })
    }
}

/// An EN 1993-1-9 detail category: the reference fatigue strength Δσ_C (or Δτ_C) at 2·10⁶
/// cycles, and whether it is a direct or a shear category.
///
/// Text form ([`DetailCategory::parse`], [`FromStr`], [`fmt::Display`]): `"160"` is the direct
/// category 160, `"100t"` the shear category 100 (also accepted: `"tau100"`, `"τ100"`,
/// `"shear100"`, `"100 shear"`, `"sigma160"`, `"σ160"`, `"160d"`; case and spaces ignored).
/// Display writes `"160"` and `"100t"`, which parse back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct DetailCategory {
    kind: StressKind,
    delta_c_mpa: u32,
}

fn list(categories: &[u32]) -> String {
    categories
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

fn valid_list(kind: StressKind) -> String {
    match kind {
        StressKind::Direct => list(&DIRECT_CATEGORIES_MPA),
        StressKind::Shear => format!("{} (shear, e.g. \"100t\")", list(&SHEAR_CATEGORIES_MPA)),
    }
}

impl DetailCategory {
    /// Direct-stress category Δσ_C = `delta_c_mpa` MPa.
    ///
    /// # Errors
    /// [`FatigueError::UnknownCategory`] (listing the valid ones) if it is not one of
    /// [`DIRECT_CATEGORIES_MPA`].
    pub fn direct(delta_c_mpa: u32) -> Result<Self, FatigueError> {
        Self::of_kind(StressKind::Direct, delta_c_mpa)
    }

    /// Shear-stress category Δτ_C = `delta_c_mpa` MPa.
    ///
    /// # Errors
    /// [`FatigueError::UnknownCategory`] if it is not one of [`SHEAR_CATEGORIES_MPA`].
    pub fn shear(delta_c_mpa: u32) -> Result<Self, FatigueError> {
        Self::of_kind(StressKind::Shear, delta_c_mpa)
    }

    /// Category of the given kind.
    ///
    /// # Errors
    /// [`FatigueError::UnknownCategory`] if the standard has no such category.
    pub fn of_kind(kind: StressKind, delta_c_mpa: u32) -> Result<Self, FatigueError> {
        let valid: &[u32] = match kind {
            StressKind::Direct => &DIRECT_CATEGORIES_MPA,
            StressKind::Shear => &SHEAR_CATEGORIES_MPA,
        };
        if valid.contains(&delta_c_mpa) {
            Ok(Self { kind, delta_c_mpa })
        } else {
            Err(FatigueError::UnknownCategory {
                kind,
                requested: delta_c_mpa.to_string(),
                valid: valid_list(kind),
            })
        }
    }

    /// Parse the text form (see the type's docs).
    ///
    /// # Errors
    /// [`FatigueError::UnknownCategory`] for text that is no category.
    pub fn parse(text: &str) -> Result<Self, FatigueError> {
        let cleaned: String = text
            .chars()
            .filter(|c| !c.is_whitespace())
            .flat_map(char::to_lowercase)
            .collect();
        // Whole words first, so that the "t" of "direct" is not taken for the shear mark.
        const MARKS: [(&str, StressKind); 8] = [
            ("shear", StressKind::Shear),
            ("direct", StressKind::Direct),
            ("sigma", StressKind::Direct),
            ("tau", StressKind::Shear),
            ("τ", StressKind::Shear),
            ("σ", StressKind::Direct),
            ("t", StressKind::Shear),
            ("d", StressKind::Direct),
        ];
        let (kind, digits) = MARKS
            .iter()
            .find_map(|&(mark, kind)| {
                cleaned
                    .strip_prefix(mark)
                    .or_else(|| cleaned.strip_suffix(mark))
                    .map(|rest| (kind, rest))
            })
            .unwrap_or((StressKind::Direct, cleaned.as_str()));
        let unknown = || FatigueError::UnknownCategory {
            kind,
            requested: text.to_string(),
            valid: format!(
                "direct {}; shear {}",
                valid_list(StressKind::Direct),
                valid_list(StressKind::Shear)
            ),
        };
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(unknown());
        }
        let number: u32 = digits.parse().map_err(|_| unknown())?;
        Self::of_kind(kind, number)
    }

    /// Direct or shear.
    pub fn kind(&self) -> StressKind {
        self.kind
    }

    /// The category number, Δσ_C (or Δτ_C) in MPa.
    pub fn delta_c_mpa(&self) -> u32 {
        self.delta_c_mpa
    }

    /// Slope m of the curve above the knee (3 for direct, 5 for shear stress).
    pub fn slope(&self) -> f64 {
        match self.kind {
            StressKind::Direct => 3.0,
            StressKind::Shear => 5.0,
        }
    }
}

impl fmt::Display for DetailCategory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            StressKind::Direct => write!(f, "{}", self.delta_c_mpa),
            StressKind::Shear => write!(f, "{}t", self.delta_c_mpa),
        }
    }
}

impl FromStr for DetailCategory {
    type Err = FatigueError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// A design fatigue strength curve of EN 1993-1-9 (Figures 7.1 and 7.2).
///
/// Design strengths: Δσ_C,d = k_s·Δσ_C/γ_Mf, and Δσ_D,d, Δσ_L,d derived from it. Ranges are
/// multiplied by γ_Ff before they meet the curve. Direct stress:
///
/// * N = 2·10⁶ (Δσ_C,d/(γ_Ff Δσ))³ for γ_Ff Δσ ≥ Δσ_D,d = (2/5)^(1/3) Δσ_C,d,
/// * N = 5·10⁶ (Δσ_D,d/(γ_Ff Δσ))⁵ for Δσ_L,d ≤ γ_Ff Δσ < Δσ_D,d, Δσ_L,d = (5/100)^(1/5) Δσ_D,d,
/// * N = ∞ below Δσ_L,d.
///
/// Shear stress: N = 2·10⁶ (Δτ_C,d/(γ_Ff Δτ))⁵ down to Δτ_L,d = (2/100)^(1/5) Δτ_C,d, ∞ below.
///
/// **Invariant:** γ_Ff ≥ 1, γ_Mf ≥ 1 and 0 < k_s ≤ 1, all finite.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Ec3Curve {
    category: DetailCategory,
    gamma_ff: f64,
    gamma_mf: f64,
    size_factor: f64,
}

fn check_partial_factor(name: &'static str, value: f64) -> Result<f64, FatigueError> {
    if value.is_finite() && value >= 1.0 {
        Ok(value)
    } else {
        Err(FatigueError::InvalidPartialFactor { name, value })
    }
}

impl Ec3Curve {
    /// The characteristic curve of `category`: γ_Ff = γ_Mf = 1, k_s = 1.
    pub fn new(category: DetailCategory) -> Self {
        Self {
            category,
            gamma_ff: 1.0,
            gamma_mf: 1.0,
            size_factor: 1.0,
        }
    }

    /// Set γ_Ff, the partial factor on the stress ranges (recommended 1.0).
    ///
    /// # Errors
    /// [`FatigueError::InvalidPartialFactor`] unless finite and ≥ 1.
    pub fn with_gamma_ff(self, gamma_ff: f64) -> Result<Self, FatigueError> {
        Ok(Self {
            gamma_ff: check_partial_factor("gamma_ff", gamma_ff)?,
            ..self
        })
    }

    /// Set γ_Mf, the partial factor on the fatigue strength (Table 3.1: 1.00, 1.15 or 1.35).
    ///
    /// # Errors
    /// [`FatigueError::InvalidPartialFactor`] unless finite and ≥ 1.
    pub fn with_gamma_mf(self, gamma_mf: f64) -> Result<Self, FatigueError> {
        Ok(Self {
            gamma_mf: check_partial_factor("gamma_mf", gamma_mf)?,
            ..self
        })
    }

    /// Set the size-effect reduction factor k_s (e.g. (25/t)^0.2), which multiplies Δσ_C.
    ///
    /// # Errors
    /// [`FatigueError::InvalidSizeFactor`] unless finite and in (0, 1].
    pub fn with_size_factor(self, k_s: f64) -> Result<Self, FatigueError> {
        if k_s.is_finite() && k_s > 0.0 && k_s <= 1.0 {
            Ok(Self {
                size_factor: k_s,
                ..self
            })
        } else {
            Err(FatigueError::InvalidSizeFactor { value: k_s })
        }
    }

    /// The detail category.
    pub fn category(&self) -> DetailCategory {
        self.category
    }

    /// γ_Ff.
    pub fn gamma_ff(&self) -> f64 {
        self.gamma_ff
    }

    /// γ_Mf.
    pub fn gamma_mf(&self) -> f64 {
        self.gamma_mf
    }

    /// k_s.
    pub fn size_factor(&self) -> f64 {
        self.size_factor
    }

    /// Design reference strength Δσ_C,d = k_s·Δσ_C/γ_Mf in Pa (at N_C = 2·10⁶).
    pub fn delta_c_pa(&self) -> f64 {
        self.size_factor * f64::from(self.category.delta_c_mpa) * PA_PER_MPA / self.gamma_mf
    }

    /// Design constant-amplitude fatigue limit in Pa: the range below which constant-amplitude
    /// cycles do no damage. Direct stress: Δσ_D,d = (2/5)^(1/3) Δσ_C,d (at N_D = 5·10⁶).
    /// Shear stress has no separate constant-amplitude limit; this returns Δτ_L,d.
    pub fn delta_d_pa(&self) -> f64 {
        match self.category.kind {
            StressKind::Direct => (2.0f64 / 5.0).cbrt() * self.delta_c_pa(),
            StressKind::Shear => self.delta_l_pa(),
        }
    }

    /// Design cut-off limit in Pa (at N_L = 10⁸): Δσ_L,d = (5/100)^(1/5) Δσ_D,d for direct,
    /// Δτ_L,d = (2/100)^(1/5) Δτ_C,d for shear stress.
    pub fn delta_l_pa(&self) -> f64 {
        match self.category.kind {
            StressKind::Direct => (5.0f64 / 100.0).powf(0.2) * self.delta_d_pa(),
            StressKind::Shear => (2.0f64 / 100.0).powf(0.2) * self.delta_c_pa(),
        }
    }

    /// Endurance N of a stress range (Pa) on the design curve; γ_Ff is applied to the range and
    /// its sign is ignored. `f64::INFINITY` below the cut-off (and for a zero range); NaN for NaN.
    pub fn cycles_to_failure(&self, range_pa: f64) -> f64 {
        let r = self.gamma_ff * range_pa.abs();
        if r.is_nan() {
            return f64::NAN;
        }
        if r < self.delta_l_pa() {
            return f64::INFINITY;
        }
        match self.category.kind {
            StressKind::Direct => {
                let d = self.delta_d_pa();
                if r >= d {
                    N_C * (self.delta_c_pa() / r).powi(3)
                } else {
                    N_D * (d / r).powi(5)
                }
            }
            StressKind::Shear => N_C * (self.delta_c_pa() / r).powi(5),
        }
    }

    /// Palmgren-Miner damage D = Σ count_i / N(range_i) of a cycle set (ranges in Pa).
    pub fn damage(&self, cycles: &[Cycle]) -> f64 {
        cycles
            .iter()
            .map(|c| c.count / self.cycles_to_failure(c.range))
            .sum()
    }

    /// Damage-equivalent constant-amplitude range (Pa, without γ_Ff) at `n_ref` cycles, e.g.
    /// Δσ_E,2 for `n_ref` = 2·10⁶.
    ///
    /// The damage D is summed on the full design curve (m = 3 and m = 5 branches, cut-off), then
    /// mapped onto the reference slope through (N_C, Δσ_C,d) (m = 3 for direct, m = 5 for shear
    /// stress): Δσ_E = Δσ_C,d/γ_Ff · (D·N_C/n_ref)^(1/m). For direct stress and n_ref = 2·10⁶
    /// this is the usual Δσ_E,2 = [(Σ n_i Δσ_i³ + Σ n_j Δσ_j⁵/Δσ_D²)/2·10⁶]^(1/3) (unit partial
    /// factors), and it makes the EN 1993-1-9 check γ_Ff Δσ_E,2 ≤ Δσ_C/γ_Mf (8.2) equivalent to
    /// D ≤ 1. A constant-amplitude block of `n_ref` cycles at or above Δσ_D therefore has its own
    /// range as equivalent range; a block below Δσ_D maps to a lower one (its damage is on the
    /// m = 5 branch). Returns 0 for no damage, NaN for `n_ref` not > 0.
    pub fn equivalent_range_pa(&self, cycles: &[Cycle], n_ref: f64) -> f64 {
        self.equivalent_range_for_damage_pa(self.damage(cycles), n_ref)
    }

    /// The equivalent range (see [`Ec3Curve::equivalent_range_pa`]) for a given damage sum.
    pub fn equivalent_range_for_damage_pa(&self, damage: f64, n_ref: f64) -> f64 {
        if n_ref.is_nan() || n_ref <= 0.0 {
            return f64::NAN;
        }
        self.delta_c_pa() / self.gamma_ff * (damage * N_C / n_ref).powf(1.0 / self.category.slope())
    }

    /// Points (N, Δσ in Pa) of the design curve for plotting, with N log-spaced over
    /// `[n_min, n_max]` (`n_points` of them, both ends included) and the knees N_D (direct) and
    /// N_L inserted where they fall inside. Δσ is the range that meets the curve at N, i.e. the
    /// design strength divided by γ_Ff, so `cycles_to_failure(Δσ) = N` up to rounding; beyond N_L
    /// the cut-off Δσ_L is drawn as a horizontal line. Empty if the arguments do not describe a
    /// range (`n_min` ≤ 0, `n_max` < `n_min`, non-finite, or `n_points` = 0).
    pub fn curve_points(&self, n_min: f64, n_max: f64, n_points: usize) -> Vec<(f64, f64)> {
        if !(n_min > 0.0 && n_max >= n_min && n_max.is_finite()) || n_points == 0 {
            return Vec::new();
        }
        let (lo, hi) = (n_min.ln(), n_max.ln());
        let mut ns: Vec<f64> = (0..n_points)
            .map(|i| {
                if n_points == 1 {
                    n_min
                } else {
                    (lo + (hi - lo) * i as f64 / (n_points - 1) as f64).exp()
                }
            })
            .collect();
        if n_points > 1 {
            // Exact ends despite exp(ln(x)) rounding.
            ns[0] = n_min;
            ns[n_points - 1] = n_max;
        }
        let knees: &[f64] = match self.category.kind {
            StressKind::Direct => &[N_D, N_L],
            StressKind::Shear => &[N_L],
        };
        for &knee in knees {
            if knee > n_min && knee < n_max && !ns.contains(&knee) {
                ns.push(knee);
            }
        }
        ns.sort_by(f64::total_cmp);
        ns.into_iter()
            .map(|n| (n, self.range_at_cycles(n)))
            .collect()
    }

    /// Range (Pa, without γ_Ff) that the design curve endures `n` times; Δσ_L beyond N_L.
    fn range_at_cycles(&self, n: f64) -> f64 {
        let strength = match self.category.kind {
            StressKind::Direct if n <= N_D => self.delta_c_pa() * (N_C / n).cbrt(),
            StressKind::Direct if n <= N_L => self.delta_d_pa() * (N_D / n).powf(0.2),
            StressKind::Shear if n <= N_L => self.delta_c_pa() * (N_C / n).powf(0.2),
            _ => self.delta_l_pa(),
        };
        strength / self.gamma_ff
    }
}
