//! Graceful stop for batch systems. A job that reaches its wall-clock limit is killed, and the
//! steps since its last checkpoint are lost; so a run stops by itself at a step boundary, with
//! a checkpoint that `--restart` continues from, when
//!
//! - a signal arrives: SIGUSR1 or SIGUSR2 (OpenMPI's `mpirun` forwards both to every rank;
//!   Slurm's `--signal=USR1@300` sends one to the tasks of `srun` ahead of the limit), or
//!   SIGTERM / SIGINT sent to the ranks themselves (`srun`, `kill`). `mpirun` answers SIGTERM
//!   by killing the ranks within about a second, too soon for a step to end, so send it
//!   SIGUSR1. A PETSc built with an MPI other than Open MPI installs its own SIGTERM handler,
//!   which runs first and aborts: there too, use SIGUSR1;
//! - or the next step would end past `--max-wall-time`. The forecast is the slowest step so
//!   far plus half of it for the checkpoint; the clock starts when the run reads its case (MPI
//!   start-up is not counted), at least one step is made, and the last step's field output is
//!   not forecast: leave the batch limit a few minutes beyond it.
//!
//! Ranks receive signals at different moments, so the decision is collective: one all-reduce
//! of a small integer per step. A second SIGINT or SIGTERM ends the process at once; a signal
//! during set-up stops the run after its first step.
use super::RunError;
use crate::ffi::signal::record_signal;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1, SIGUSR2};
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

/// Watches for stop signals and the wall-clock limit. After it is dropped, the signals take
/// their default action again (signal-hook cannot uninstall its handler, so each signal's
/// first action is a default action armed by `done`). So there is one per process: a second
/// would find the first's armed defaults ahead of its own handlers.
pub struct StopWatch {
    /// The last stop signal received (0: none), set by the handlers.
    received: Arc<AtomicUsize>,
    /// Set on drop: from then on every handled signal acts as if unhandled.
    done: Arc<AtomicBool>,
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
        let done = Arc::new(AtomicBool::new(false));
        // Set by a first SIGINT or SIGTERM only: a second one ends the process at once, as
        // without the handler (a SIGUSR1 does not arm it).
        let terminating = Arc::new(AtomicBool::new(false));
        let default_if = |signal, flag: &Arc<AtomicBool>| {
            signal_hook::flag::register_conditional_default(signal, Arc::clone(flag))
                .map_err(RunError::Signals)
        };
        for signal in SIGNALS {
            // The actions run in the order they were registered: the armed defaults first.
            default_if(signal, &done)?;
            let terminal = signal == SIGINT || signal == SIGTERM;
            if terminal {
                default_if(signal, &terminating)?;
            }
            let also = terminal.then(|| Arc::clone(&terminating));
            record_signal(signal, Arc::clone(&received), also).map_err(RunError::Signals)?;
        }
        Ok(StopWatch {
            received,
            done,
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
        self.done.store(true, Ordering::SeqCst);
    }
}

/// Parses `--max-wall-time`: seconds (`3600`, `90.5`), `[HH:]MM:SS`, or with days as Slurm
/// writes them, `D-HH[:MM[:SS]]` (`1-12` and `1-12:00` are 36 hours).
pub fn parse_wall_time(text: &str) -> Result<Duration, String> {
    let bad = || {
        format!(
            "invalid wall time `{text}`: give seconds (3600), [HH:]MM:SS (01:00:00) or \
             D-HH[:MM[:SS]] (1-12:00)"
        )
    };
    let fields = |clock: &str| -> Result<Vec<u64>, String> {
        clock
            .split(':')
            .map(|f| f.parse().map_err(|_| bad()))
            .collect()
    };
    let seconds = match text.split_once('-') {
        Some((days, clock)) => {
            let days: u64 = days.parse().map_err(|_| bad())?;
            let f = fields(clock)?;
            if f.len() > 3 {
                return Err(bad());
            }
            // Hours first: D-H, D-H:M, D-H:M:S.
            let hms = [3600.0, 60.0, 1.0];
            86_400.0 * days as f64 + f.iter().zip(hms).map(|(&v, w)| v as f64 * w).sum::<f64>()
        }
        None if !text.contains(':') => text.parse::<f64>().map_err(|_| bad())?,
        None => {
            let f = fields(text)?;
            if f.len() > 3 {
                return Err(bad());
            }
            // Seconds last: M:S, H:M:S.
            f.iter().fold(0.0, |total, &v| total * 60.0 + v as f64)
        }
    };
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(bad());
    }
    Duration::try_from_secs_f64(seconds).map_err(|_| bad())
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
        // Slurm's day forms count hours first.
        assert_eq!(s("1-12"), Ok(129_600.0));
        assert_eq!(s("1-12:00"), Ok(129_600.0));
        assert_eq!(s("2-0:30"), Ok(174_600.0));
        let huge = ["1e20", "999999999999999-00:00:00", "inf", "NaN"];
        let malformed = [
            "",
            "0",
            "-5",
            "1:2:3:4",
            "ab",
            "1-",
            "10:xx",
            "1-1:2:3:4",
            "0:00",
        ];
        for bad in huge.iter().chain(&malformed) {
            let e = parse_wall_time(bad).expect_err(bad);
            assert!(e.contains("D-HH[:MM[:SS]]"), "{bad}: {e}");
        }
    }
}
