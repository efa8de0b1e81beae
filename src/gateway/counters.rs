//! Counters of everything the daemon drops, rejects or survives.
//!
//! Every dropped frame and every rejected value increments exactly one counter here. They are
//! shown in the status messages on the bus (saturated to the signal width), in the periodic
//! log line, in systemd's STATUS= and in the end-of-run summary. Counters never decrease and
//! never wrap (u64).

use std::fmt;

/// All counters of one run (reset only by a restart, not by a reload).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Input frames accepted (decoded, checked, used).
    pub frames_accepted: u64,
    /// Frames whose ID is not a mapped input (dropped).
    pub unknown_id: u64,
    /// Frames of a mapped ID with a length other than the DBC's (dropped).
    pub wrong_length: u64,
    /// Frames failing the E2E CRC (dropped).
    pub e2e_crc: u64,
    /// Frames failing the E2E alive counter check (dropped).
    pub e2e_counter: u64,
    /// Frames repeating the previous frame's E2E alive counter: the same payload sent again,
    /// discarded (it carries nothing new) and not held against the input (AUTOSAR `REPEATED`).
    pub e2e_repeated: u64,
    /// Frames whose timestamp went backwards relative to the previous frame (dropped).
    pub time_reversed: u64,
    /// Decoded values rejected: outside their DBC range, or not finite after conversion.
    pub values_rejected: u64,
    /// Input transitions into Timeout.
    pub timeouts: u64,
    /// Observer (re-)initializations after their inputs became valid.
    pub observer_inits: u64,
    /// Observer steps taken.
    pub observer_steps: u64,
    /// Output frames handed to the bus.
    pub tx_frames: u64,
    /// Output frames retried after ENOBUFS / a full queue.
    pub tx_retries: u64,
    /// Output frames dropped after the bounded retry, or replaced by a newer frame (stale).
    pub tx_dropped: u64,
    /// CAN error frames received (any class).
    pub bus_errors: u64,
    /// Controller went bus-off.
    pub bus_off: u64,
    /// Controller reached error-passive.
    pub error_passive: u64,
    /// Controller reached error-warning.
    pub error_warning: u64,
    /// Controller restarted after bus-off.
    pub restarted: u64,
    /// Interface went down or disappeared.
    pub interface_down: u64,
    /// Interface reopened after being down.
    pub reopened: u64,
    /// Reloads applied (SIGHUP with a valid config).
    pub reloads: u64,
    /// Reloads refused (SIGHUP with an invalid config; the old config stays).
    pub reloads_failed: u64,
    /// Log notices not queued because the queue was full (a caller that never drains it).
    pub notices_dropped: u64,
}

impl Counters {
    /// All dropped input frames, whatever the reason.
    pub fn frames_dropped(&self) -> u64 {
        self.unknown_id + self.wrong_length + self.e2e_crc + self.e2e_counter + self.time_reversed
    }

    /// All E2E failures.
    pub fn e2e_errors(&self) -> u64 {
        self.e2e_crc + self.e2e_counter
    }
}

impl fmt::Display for Counters {
    /// One line: `accepted=… dropped=… (unknown_id=… …) rejected=… timeouts=… tx=… tx_dropped=…`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "accepted={} dropped={} (unknown_id={} wrong_length={} e2e_crc={} e2e_counter={} \
             time_reversed={}) e2e_repeated={} rejected_values={} timeouts={} observer_inits={} tx={} \
             tx_retries={} tx_dropped={} bus_errors={} (bus_off={} passive={} warning={} \
             restarted={}) if_down={} reopened={}",
            self.frames_accepted,
            self.frames_dropped(),
            self.unknown_id,
            self.wrong_length,
            self.e2e_crc,
            self.e2e_counter,
            self.time_reversed,
            self.e2e_repeated,
            self.values_rejected,
            self.timeouts,
            self.observer_inits,
            self.tx_frames,
            self.tx_retries,
            self.tx_dropped,
            self.bus_errors,
            self.bus_off,
            self.error_passive,
            self.error_warning,
            self.restarted,
            self.interface_down,
            self.reopened,
        )?;
        if self.notices_dropped > 0 {
            write!(f, " notices_dropped={}", self.notices_dropped)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_sums_every_drop_reason() {
        let c = Counters {
            unknown_id: 1,
            wrong_length: 2,
            e2e_crc: 4,
            e2e_counter: 8,
            time_reversed: 16,
            e2e_repeated: 32,
            values_rejected: 100,
            ..Counters::default()
        };
        assert_eq!(c.frames_dropped(), 31, "a repeated frame is discarded, nothing is lost");
        assert_eq!(c.e2e_errors(), 12, "a repeated frame is no E2E error");
        let line = c.to_string();
        assert!(line.contains("dropped=31") && line.contains("rejected_values=100"), "{line}");
        assert!(line.contains(" e2e_repeated=32 "), "{line}");
    }
}
