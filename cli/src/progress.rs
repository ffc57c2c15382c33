//! Progress of long commands on stderr: an `indicatif` bar with the rate in
//! element-steps/s and the ETA when stderr is a terminal, otherwise (CI, logs, a pipe)
//! one plain line per 10 %.
//!
//! ```no_run
//! # use krossa_cli::progress::Progress;
//! let mut p = Progress::new("run", 400_000, 96); // steps of this invocation, elements
//! for step in (0..=400_000).step_by(2_000) {
//!     p.update(step, &format!("t = {:.3} s", step as f64 * 1e-6));
//! }
//! p.finish();
//! ```
//!
//! A study that runs several worlds makes one `Progress` per run (its label says which).

use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

/// A progress display over a known number of steps.
pub struct Progress {
    label: String,
    total: u64,
    elements: u64,
    started: Instant,
    bar: Option<ProgressBar>,
    next_tenth: u64,
    /// Bodies now, when the world grows or shrinks during the run ([`Progress::set_bodies`]).
    bodies: Option<u64>,
    /// Element-steps done so far, counted with the body count of each interval.
    element_steps: f64,
    last_steps: u64,
    /// The measured rate (f64 bits) the bar shows when the body count varies.
    shown_rate: Arc<AtomicU64>,
}

fn rate_text(element_steps_per_s: f64) -> String {
    if element_steps_per_s.is_finite() && element_steps_per_s > 0.0 {
        format!("{element_steps_per_s:.3e}")
    } else {
        "-".to_string()
    }
}

fn eta_text(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "-".into();
    }
    let s = seconds.round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

impl Progress {
    /// Progress of `total_steps` steps of a world of `elements` bodies (for the rate in
    /// element-steps/s), labelled `label`; a bar when stderr is a terminal, plain lines
    /// otherwise.
    pub fn new(label: &str, total_steps: u64, elements: u64) -> Self {
        let shown_rate = Arc::new(AtomicU64::new(f64::NAN.to_bits()));
        let shown = Arc::clone(&shown_rate);
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(
                Some(total_steps.max(1)),
                ProgressDrawTarget::stderr(),
            );
            let template = format!(
                "{label} [{{bar:32.cyan/blue}}] {{percent:>3}}% {{msg}}  {{rate}} element-steps/s  ETA {{eta}}"
            );
            let style = ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .with_key(
                    "rate",
                    move |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let measured = f64::from_bits(shown.load(Ordering::Relaxed));
                        let rate = if measured.is_nan() {
                            state.per_sec() * elements as f64
                        } else {
                            measured
                        };
                        let _ = w.write_str(&rate_text(rate));
                    },
                )
                .progress_chars("=> ");
            bar.set_style(style);
            bar
        });
        Self {
            label: label.to_string(),
            total: total_steps,
            elements,
            started: Instant::now(),
            bar,
            next_tenth: 1,
            bodies: None,
            element_steps: 0.0,
            last_steps: 0,
            shown_rate,
        }
    }

    /// The world now has `bodies` bodies (a crusher's world grows with the feed and
    /// shrinks with the discharge): from here on the rate counts the steps done since the
    /// last update with this count, instead of the count given to [`Progress::new`].
    pub fn set_bodies(&mut self, bodies: u64) {
        self.bodies = Some(bodies);
    }

    /// `done_steps` of the total are done; `message` says where (e.g. `t = 0.12 s`).
    pub fn update(&mut self, done_steps: u64, message: &str) {
        let n = self.bodies.unwrap_or(self.elements);
        self.element_steps += done_steps.saturating_sub(self.last_steps) as f64 * n as f64;
        self.last_steps = done_steps;
        let elapsed = self.started.elapsed().as_secs_f64();
        if self.bodies.is_some() {
            let rate = self.element_steps / elapsed.max(1e-9);
            self.shown_rate.store(rate.to_bits(), Ordering::Relaxed);
        }
        if let Some(bar) = &self.bar {
            bar.set_position(done_steps);
            bar.set_message(message.to_string());
            return;
        }
        let total = self.total.max(1);
        let tenth = (10 * done_steps / total).min(10);
        if tenth < self.next_tenth {
            return;
        }
        self.next_tenth = tenth + 1;
        let rate = done_steps as f64 / elapsed.max(1e-9);
        let left = (self.total.saturating_sub(done_steps)) as f64 / rate;
        eprintln!(
            "{}: {:>3}% {message}, {} element-steps/s, ETA {}",
            self.label,
            10 * tenth,
            rate_text(self.element_steps / elapsed.max(1e-9)),
            eta_text(left)
        );
    }

    /// Removes the bar (plain lines stay as they are).
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A backend of `kind` (`threads`: the CPU pool, 0 = all cores), having said on stderr
/// what the run is stepped on ([`krossa_dem::Backend::describe`]) and what the user should
/// know about it ([`krossa_dem::Backend::warning`]).
///
/// # Errors
/// Those of [`krossa_dem::BackendKind::create`].
pub fn announced_backend(
    kind: krossa_dem::BackendKind,
    threads: usize,
) -> anyhow::Result<Box<dyn krossa_dem::Backend>> {
    let backend = kind.create(threads)?;
    eprintln!("backend: {}", backend.describe());
    if let Some(w) = backend.warning() {
        eprintln!("warning: {w}");
    }
    Ok(backend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_and_rate_texts() {
        assert_eq!(eta_text(5.4), "5 s");
        assert_eq!(eta_text(125.0), "2 min 05 s");
        assert_eq!(eta_text(7322.0), "2 h 02 min");
        assert_eq!(eta_text(f64::INFINITY), "-");
        assert_eq!(rate_text(1.234e6), "1.234e6");
        assert_eq!(rate_text(0.0), "-");
    }
}
