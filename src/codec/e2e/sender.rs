//! The sender side of E2E over a message's life: the alive counter and `protect`, so a sender
//! never counts outside the profile's range (the receiver side is [`crate::codec::e2e::E2eChecker`]).

use crate::codec::e2e::{E2eError, E2eSpec};

/// One sent message's E2E state: the spec and the next alive counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct E2eSender {
    spec: E2eSpec,
    counter: u16,
}

impl E2eSender {
    /// A sender whose first frame carries counter 0.
    pub const fn new(spec: E2eSpec) -> Self {
        Self { spec, counter: 0 }
    }

    /// Protect `data` ([`E2eSpec::protect`]) with the next counter, then advance it
    /// ([`E2eSpec::next_counter`]); a payload too short for the profile is an error and
    /// the counter stays.
    pub fn protect(&mut self, data: &mut [u8]) -> Result<(), E2eError> {
        self.spec.protect(self.counter, data)?;
        self.counter = self.spec.next_counter(self.counter);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::e2e::{E2eChecker, E2eStatus, Profile};

    #[test]
    fn a_sender_never_repeats_or_skips_a_counter() {
        for profile in [Profile::P01, Profile::P02, Profile::P05, Profile::P11] {
            let spec = E2eSpec::new(profile, 0x42).unwrap();
            let (mut tx, mut rx) = (E2eSender::new(spec), E2eChecker::new(spec, 1));
            let mut d = [0u8; 8];
            // Past 65 536 frames, where a wrapping u16 counter repeats a value for P01/P11.
            for i in 0..70_000u32 {
                tx.protect(&mut d).unwrap();
                let want = if i == 0 { E2eStatus::Initial } else { E2eStatus::Ok };
                assert_eq!(rx.check(&d), want, "{profile:?} frame {i}");
            }
            // Too short: an error, and the next good frame still follows in sequence.
            assert!(tx.protect(&mut [0u8; 1]).is_err());
            tx.protect(&mut d).unwrap();
            assert_eq!(rx.check(&d), E2eStatus::Ok, "{profile:?}");
        }
    }
}
