//! Graceful stop for batch systems. A job that reaches its wall-clock limit is killed, and the
//! steps since its last checkpoint are lost; so a run stops by itself at a step boundary, with
//! a checkpoint that `--restart` continues from, when
//!
//! - a signal arrives: SIGUSR1 or SIGUSR2 (OpenMPI's `mpirun` forwards both to every rank;
//!   Slurm's `--signal=USR1@300` sends one to the tasks of `srun` ahead of the limit), or
//!   SIGTERM / SIGINT sent to the ranks themselves (`srun`, `kill`). `mpirun` answers SIGTERM by killing the ranks
//!   within about a second, too soon for a step to end, so send it SIGUSR1;
//! - or the next step would end past `--max-wall-time` (the slowest step so far, plus half of
//!   it as a margin for the checkpoint, is the forecast).
//!
//! Ranks receive signals at different moments, so the decision is collective: one
//! all-reduce of a small integer per step. A second SIGINT or SIGTERM ends the process at once.
use super::RunError;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1, SIGUSR2};
use signal_hook::SigId;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The signals that ask for a graceful stop.
const SIGNALS: [i32; 4] = [SIGUSR1, SIGUSR2, SIGTERM, SIGINT];

/// Why a run stopped before its last step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// A signal (its number) reached at least one rank.
    Signal(i32),
    /// The next step would have ended past the wall-clock limit.
    WallTime(Duration),
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Signal(s) => write!(f, "signal {} received", signal_name(*s)),
            StopReason::WallTime(limit) => {
                write!(f, "wall-clock limit {} s reached", limit.as_secs_f64())
            }
        }
    }
}

fn signal_name(signal: i32) -> String {
    match signal {
        SIGUSR1 => "SIGUSR1".into(),
        SIGUSR2 => "SIGUSR2".into(),
        SIGTERM => "SIGTERM".into(),
        SIGINT => "SIGINT".into(),
        other => other.to_string(),
    }
}

/// Watches for stop signals and the wall-clock limit; the handlers are removed on drop.
pub struct StopWatch {
    /// The last stop signal received (0: none), set by the handlers.
    received: Arc<AtomicUsize>,
    handlers: Vec<SigId>,
    start: Instant,
    limit: Option<Duration>,
    /// Longest step so far, in seconds (the forecast of the next one).
    slowest: f64,
}

impl StopWatch {
    /// Install the handlers. `start`: when the run began; `limit`: the wall-clock budget from
    /// then (`--max-wall-time`).
    pub fn new(start: Instant, limit: Option<Duration>) -> Result<Self, RunError> {
        let received = Arc::new(AtomicUsize::new(0));
        let asked = Arc::new(AtomicBool::new(false));
        let failed = |e: std::io::Error| RunError::Input(format!("cannot handle signals: {e}"));
        let mut handlers = Vec::with_capacity(SIGNALS.len() + 2);
        for signal in SIGNALS {
            if signal == SIGINT || signal == SIGTERM {
                // A second Ctrl-C (or SIGTERM) ends the process at once, as without the
                // handler; the handlers run in order, so this one sees the first's flag.
                let second = Arc::clone(&asked);
                let exit = 128 + signal;
                handlers.push(
                    signal_hook::flag::register_conditional_shutdown(signal, exit, second)
                        .map_err(failed)?,
                );
            }
            let (flag, asked) = (Arc::clone(&received), Arc::clone(&asked));
            // SAFETY: the handler only stores to atomics, which is async-signal-safe.
            let id = unsafe {
                signal_hook::low_level::register(signal, move || {
                    flag.store(signal as usize, Ordering::SeqCst);
                    asked.store(true, Ordering::SeqCst);
                })
            }
            .map_err(failed)?;
            handlers.push(id);
        }
        Ok(StopWatch {
            received,
            handlers,
            start,
            limit,
            slowest: 0.0,
        })
    }

    /// Record the duration of a finished step (seconds).
    pub fn step_took(&mut self, seconds: f64) {
        self.slowest = self.slowest.max(seconds);
    }

    /// Whether the run should stop now, the same answer on every rank (collective).
    pub fn poll(&self, comm: &SimpleCommunicator) -> Option<StopReason> {
        let signal = self.received.load(Ordering::SeqCst) as i32;
        let elapsed = self.start.elapsed().as_secs_f64();
        let late = self
            .limit
            .is_some_and(|l| elapsed + 1.5 * self.slowest > l.as_secs_f64());
        // Rank 0's clock decides the wall-time stop; any rank's signal stops all.
        let local = [signal, i32::from(late && comm.rank() == 0)];
        let mut any = [0i32; 2];
        comm.all_reduce_into(&local[..], &mut any[..], SystemOperation::max());
        match any {
            [s, _] if s > 0 => Some(StopReason::Signal(s)),
            [_, 1] => self.limit.map(StopReason::WallTime),
            _ => None,
        }
    }
}

impl Drop for StopWatch {
    fn drop(&mut self) {
        for id in self.handlers.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

/// Parses `--max-wall-time`: seconds (`3600`, `90.5`) or `[[D-]HH:]MM:SS` as batch systems
/// write it (`1-00:00:00`, `12:00:00`, `45:00`).
pub fn parse_wall_time(text: &str) -> Result<Duration, String> {
    let bad =
        || format!("invalid wall time `{text}`: give seconds (3600) or [[D-]HH:]MM:SS (01:00:00)");
    let (days, clock) = match text.split_once('-') {
        Some((d, rest)) => (d.parse::<u64>().map_err(|_| bad())?, rest),
        None => (0, text),
    };
    let parts: Vec<&str> = clock.split(':').collect();
    let seconds = if parts.len() == 1 && days == 0 {
        parts[0].parse::<f64>().map_err(|_| bad())?
    } else if (2..=3).contains(&parts.len()) {
        let mut total = 0.0;
        for p in &parts {
            let v = p.parse::<u64>().map_err(|_| bad())?;
            total = total * 60.0 + v as f64;
        }
        total + 86_400.0 * days as f64
    } else {
        return Err(bad());
    };
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(bad());
    }
    Ok(Duration::from_secs_f64(seconds))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_times_in_seconds_and_clock_forms() {
        let s = |t: &str| parse_wall_time(t).map(|d| d.as_secs_f64());
        assert_eq!(s("3600"), Ok(3600.0));
        assert_eq!(s("90.5"), Ok(90.5));
        assert_eq!(s("45:00"), Ok(2700.0));
        assert_eq!(s("12:00:00"), Ok(43_200.0));
        assert_eq!(s("1-00:00:01"), Ok(86_401.0));
        for bad in ["", "0", "-5", "1:2:3:4", "ab", "1-", "inf", "10:xx"] {
            let e = parse_wall_time(bad).expect_err(bad);
            assert!(e.contains("[[D-]HH:]MM:SS"), "{bad}: {e}");
        }
    }
}
