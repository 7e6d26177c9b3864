//! Graceful shutdown of the pull loop: SIGTERM/SIGINT stop claiming (drain), running jobs get
//! a grace period, then they are cancelled and handed back (abort). A second signal aborts at
//! once. The phases only move forward.

use std::time::Duration;

use tokio::sync::watch;

/// Where the worker is in its shutdown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    /// Claiming and running.
    Running,
    /// No new claims; running jobs may finish.
    Draining,
    /// Cancel running jobs now and hand them back as retryable failures.
    Abort,
}

/// A cloneable handle on the shutdown phase.
#[derive(Debug, Clone)]
pub struct Shutdown {
    tx: std::sync::Arc<watch::Sender<Phase>>,
    rx: watch::Receiver<Phase>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::new()
    }
}

impl Shutdown {
    /// A handle in [`Phase::Running`].
    pub fn new() -> Self {
        let (tx, rx) = watch::channel(Phase::Running);
        Shutdown {
            tx: std::sync::Arc::new(tx),
            rx,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        *self.rx.borrow()
    }

    fn advance(&self, to: Phase) {
        self.tx.send_if_modified(|p| {
            if *p < to {
                *p = to;
                true
            } else {
                false
            }
        });
    }

    /// Stop claiming; abort after `grace` (needs a tokio runtime).
    pub fn drain(&self, grace: Duration) {
        if self.phase() >= Phase::Draining {
            return;
        }
        self.advance(Phase::Draining);
        let me = self.clone();
        tokio::spawn(async move {
            tokio::time::sleep(grace).await;
            if me.phase() < Phase::Abort {
                tracing::warn!(
                    grace_s = grace.as_secs_f64(),
                    "grace period over: cancelling running jobs and handing them back"
                );
            }
            me.abort();
        });
    }

    /// Cancel running jobs now.
    pub fn abort(&self) {
        self.advance(Phase::Abort);
    }

    /// Resolves once the phase is at least `phase`.
    pub async fn reached(&self, phase: Phase) {
        let mut rx = self.rx.clone();
        let _ = rx.wait_for(|p| *p >= phase).await;
    }
}

/// Turn SIGTERM and SIGINT into [`Shutdown::drain`] (first) and [`Shutdown::abort`] (second).
/// The handlers are installed before this returns, so no signal is missed.
pub fn on_signals(shutdown: Shutdown, grace: Duration) {
    let mut signals = Signals::install();
    tokio::spawn(async move {
        let mut count = 0;
        loop {
            let which = signals.next().await;
            count += 1;
            if count == 1 {
                tracing::info!(
                    signal = which,
                    grace_s = grace.as_secs_f64(),
                    "stopping: no new claims; running jobs finish within the grace period"
                );
                shutdown.drain(grace);
            } else {
                tracing::warn!(
                    signal = which,
                    "second signal: handing running jobs back now"
                );
                shutdown.abort();
                return;
            }
        }
    });
}

/// The installed signal streams.
struct Signals {
    #[cfg(unix)]
    streams: Option<(tokio::signal::unix::Signal, tokio::signal::unix::Signal)>,
}

impl Signals {
    #[cfg(unix)]
    fn install() -> Self {
        use tokio::signal::unix::{SignalKind, signal};
        let streams = match (
            signal(SignalKind::terminate()),
            signal(SignalKind::interrupt()),
        ) {
            (Ok(t), Ok(i)) => Some((t, i)),
            _ => {
                tracing::warn!("cannot install signal handlers; SIGTERM will kill running jobs");
                None
            }
        };
        Signals { streams }
    }

    #[cfg(unix)]
    async fn next(&mut self) -> &'static str {
        match &mut self.streams {
            Some((term, int)) => tokio::select! {
                _ = term.recv() => "SIGTERM",
                _ = int.recv() => "SIGINT",
            },
            None => std::future::pending().await,
        }
    }

    #[cfg(not(unix))]
    fn install() -> Self {
        Signals {}
    }

    #[cfg(not(unix))]
    async fn next(&mut self) -> &'static str {
        let _ = tokio::signal::ctrl_c().await;
        "ctrl-c"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn drain_turns_into_abort_after_the_grace_period_and_never_goes_back() {
        let s = Shutdown::new();
        assert_eq!(s.phase(), Phase::Running);
        s.drain(Duration::from_millis(50));
        assert_eq!(s.phase(), Phase::Draining);
        let t = std::time::Instant::now();
        tokio::time::timeout(Duration::from_secs(5), s.reached(Phase::Abort))
            .await
            .expect("abort within 5 s");
        assert!(t.elapsed() >= Duration::from_millis(40));
        s.drain(Duration::from_secs(1));
        assert_eq!(s.phase(), Phase::Abort);
    }
}
