//! The strongest peak of a spectrum near a given frequency.

/// A local maximum of a sampled curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Frequency of the peak sample (Hz).
    pub frequency_hz: f64,
    /// Value at the peak sample.
    pub value: f64,
    /// Index of the peak sample.
    pub index: usize,
}

/// The strongest local maximum of `value` whose frequency lies within
/// `target_hz ± tolerance_hz`.
///
/// Sample i is a local maximum when it is above its left neighbour and not
/// below its right one (so a flat top counts once, at its first sample); the
/// first and last samples of the arrays need only their one neighbour.
/// Neighbours outside the window still count, so a curve that merely rises
/// through the window gives no peak. `None` when no local maximum lies in
/// the window, the arrays differ in length, or the window is not a finite,
/// non-negative width around a finite target. NaN values never make a peak.
pub fn peak_near(
    frequency_hz: &[f64],
    value: &[f64],
    target_hz: f64,
    tolerance_hz: f64,
) -> Option<Peak> {
    if frequency_hz.len() != value.len()
        || !target_hz.is_finite()
        || !(tolerance_hz.is_finite() && tolerance_hz >= 0.0)
    {
        return None;
    }
    let n = value.len();
    let mut best: Option<Peak> = None;
    for (index, (&f, &v)) in frequency_hz.iter().zip(value).enumerate() {
        let in_window = (f - target_hz).abs() <= tolerance_hz;
        if !in_window || v.is_nan() {
            continue;
        }
        let above_left = index == 0 || v > value[index - 1];
        let not_below_right = index + 1 == n || v >= value[index + 1];
        if above_left && not_below_right && best.is_none_or(|b| v > b.value) {
            best = Some(Peak {
                frequency_hz: f,
                value: v,
                index,
            });
        }
    }
    best
}
