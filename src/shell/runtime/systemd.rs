//! systemd integration through `sd_notify`: READY=1 once the DBC is loaded and the socket is
//! open, WATCHDOG=1 from the event loop (so a stalled loop is caught), STATUS= with a one-line
//! summary, RELOADING=1 / READY=1 around a reload and STOPPING=1 on the way out.
//!
//! Without `$NOTIFY_SOCKET` (not started by systemd) every call is a no-op. Failures to notify
//! are logged once at debug level and otherwise ignored: systemd being absent is not an error.
//! Time for the watchdog comes from the event loop's ticks; this module reads no clock.

use std::time::Duration;

use sd_notify::NotifyState;

/// The notifier of one daemon run.
#[derive(Debug)]
pub struct Systemd {
    enabled: bool,
    watchdog_interval: Option<Duration>,
    last_ping: Option<Duration>,
}

impl Systemd {
    /// Read `$NOTIFY_SOCKET` and `$WATCHDOG_USEC` (the environment is left as is, so a re-exec
    /// would still see them).
    pub fn from_env() -> Self {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        let mut usec = 0u64;
        let watchdog = sd_notify::watchdog_enabled(false, &mut usec);
        // Ping at half the configured period, as sd_watchdog_enabled(3) recommends.
        let watchdog_interval =
            (enabled && watchdog && usec > 0).then(|| Duration::from_micros(usec / 2));
        Self { enabled, watchdog_interval, last_ping: None }
    }

    /// A notifier that never notifies (tests, `--sim`, `replay`).
    pub fn disabled() -> Self {
        Self { enabled: false, watchdog_interval: None, last_ping: None }
    }

    /// Whether systemd is listening.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The watchdog ping interval, when systemd has a watchdog on this service.
    pub fn watchdog_interval(&self) -> Option<Duration> {
        self.watchdog_interval
    }

    fn send(&self, states: &[NotifyState]) {
        if !self.enabled {
            return;
        }
        if let Err(e) = sd_notify::notify(false, states) {
            tracing::debug!("sd_notify failed: {e}");
        }
    }

    /// READY=1 with a first status line.
    pub fn ready(&self, status: &str) {
        self.send(&[NotifyState::Ready, NotifyState::Status(status)]);
    }

    /// STATUS=<line>.
    pub fn status(&self, line: &str) {
        self.send(&[NotifyState::Status(line)]);
    }

    /// RELOADING=1 (followed by [`Systemd::ready`] when the reload is done or refused).
    pub fn reloading(&self) {
        match NotifyState::monotonic_usec_now() {
            Ok(now) => self.send(&[NotifyState::Reloading, now]),
            Err(_) => self.send(&[NotifyState::Reloading]),
        }
    }

    /// STOPPING=1.
    pub fn stopping(&self) {
        self.send(&[NotifyState::Stopping]);
    }

    /// Called on every tick with the loop's time: WATCHDOG=1 when half the period has passed.
    /// Returns whether a ping was sent.
    pub fn tick(&mut self, now: Duration) -> bool {
        let Some(interval) = self.watchdog_interval else { return false };
        let due = self.last_ping.is_none_or(|last| now.saturating_sub(last) >= interval);
        if due {
            self.last_ping = Some(now);
            self.send(&[NotifyState::Watchdog]);
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_pings_at_the_interval_of_loop_time() {
        let mut s = Systemd {
            enabled: false,
            watchdog_interval: Some(Duration::from_millis(500)),
            last_ping: None,
        };
        assert!(s.tick(Duration::from_millis(0)));
        assert!(!s.tick(Duration::from_millis(499)));
        assert!(s.tick(Duration::from_millis(500)));
        assert!(!s.tick(Duration::from_millis(900)));
        assert!(s.tick(Duration::from_millis(1000)));
        assert!(!Systemd::disabled().tick(Duration::from_secs(10)), "no watchdog, no ping");
    }
}
