//! Clean shutdown on SIGINT and SIGTERM.
//!
//! [`Shutdown::install`] starts a tokio task waiting for either signal; node
//! loops `select!` on [`Shutdown::wait`] and then return, so the node (and its
//! DDS participant) is dropped and announces its leaving.

use tokio::sync::watch;

/// A shutdown flag set by SIGINT/SIGTERM or by [`Shutdown::trigger`].
#[derive(Clone, Debug)]
pub struct Shutdown {
    tx: watch::Sender<Option<&'static str>>,
    rx: watch::Receiver<Option<&'static str>>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Shutdown::new()
    }
}

impl Shutdown {
    /// A flag that only [`Self::trigger`] sets (no signal handlers).
    pub fn new() -> Shutdown {
        let (tx, rx) = watch::channel(None);
        Shutdown { tx, rx }
    }

    /// A flag set on SIGINT or SIGTERM. Needs a tokio runtime.
    pub fn install() -> std::io::Result<Shutdown> {
        use tokio::signal::unix::{signal, SignalKind};
        let s = Shutdown::new();
        let mut int = signal(SignalKind::interrupt())?;
        let mut term = signal(SignalKind::terminate())?;
        let tx = s.tx.clone();
        tokio::spawn(async move {
            let why = tokio::select! {
                _ = int.recv() => "SIGINT",
                _ = term.recv() => "SIGTERM",
            };
            let _ = tx.send(Some(why));
        });
        Ok(s)
    }

    /// Set the flag (e.g. on a fatal error), waking every waiter.
    pub fn trigger(&self, reason: &'static str) {
        self.tx.send_if_modified(|v| {
            if v.is_none() {
                *v = Some(reason);
                true
            } else {
                false
            }
        });
    }

    /// Has shutdown been requested? Returns the reason.
    pub fn requested(&self) -> Option<&'static str> {
        *self.rx.borrow()
    }

    /// Resolves once shutdown is requested; returns the reason.
    pub async fn wait(&self) -> &'static str {
        let mut rx = self.rx.clone();
        loop {
            if let Some(r) = *rx.borrow_and_update() {
                return r;
            }
            if rx.changed().await.is_err() {
                return "shutdown channel closed";
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn trigger_wakes_waiters() {
        let s = Shutdown::new();
        assert_eq!(s.requested(), None);
        let s2 = s.clone();
        let h = tokio::spawn(async move { s2.wait().await });
        s.trigger("test");
        s.trigger("second is ignored");
        assert_eq!(h.await.unwrap(), "test");
        assert_eq!(s.requested(), Some("test"));
        assert_eq!(s.wait().await, "test");
    }
}
