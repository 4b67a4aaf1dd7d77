//! Progress of the time loop on rank 0: a bar with step, t, time per step and ETA when stderr
//! is a terminal; otherwise a log line about every 5 % of the run (batch jobs, CI logs).
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Reports progress on rank 0; silent elsewhere.
pub struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    steps: usize,
    /// Log every `every` steps when there is no bar (0: never).
    every: usize,
}

impl Progress {
    /// For a run of `steps` steps (plus step 0) on rank `rank`.
    pub fn new(rank: i32, steps: usize) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = (rank == 0 && terminal && steps > 0).then(|| {
            let bar =
                ProgressBar::with_draw_target(Some(steps as u64), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(
                "{bar:30} step {pos}/{len}  {msg}  elapsed {elapsed}  ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        let every = match rank == 0 && bar.is_none() {
            true => (steps / 20).max(1),
            false => 0,
        };
        Progress {
            bar,
            start: Instant::now(),
            steps,
            every,
        }
    }

    /// Step `step` (time `t`) is done.
    pub fn step(&self, step: usize, t: f64) {
        let per_step = self.start.elapsed().as_secs_f64() / (step.max(1)) as f64;
        if let Some(bar) = &self.bar {
            bar.set_position(step as u64);
            bar.set_message(format!("t = {t:.4}  {per_step:.3} s/step"));
        } else if self.every > 0 && step > 0 && (step % self.every == 0 || step == self.steps) {
            let eta = per_step * (self.steps - step) as f64;
            tracing::info!(
                "step {step}/{}  t = {t:.4}  {per_step:.3} s/step  ETA {eta:.0} s",
                self.steps
            );
        }
    }

    /// Remove the bar (before the summary is printed).
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
