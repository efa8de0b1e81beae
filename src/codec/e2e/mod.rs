//! AUTOSAR-style end-to-end protection: CRCs ([`crc`]), profiles 1, 2, 5, 11 and the sender's
//! `protect` ([`profile`]), and the receiver's check with a typed status ([`check`]).
//!
//! Sender: encode the signals, then [`E2eSender::protect`] writes the alive counter (kept in
//! the profile's range) and the CRC in place ([`E2eSpec::protect`] for a given counter). Receiver: one [`E2eChecker`] per message; [`E2eChecker::check`] says whether the
//! payload may be used and why not (CRC mismatch, repeated or jumping counter).
//! [`FixedLenVerifier`] is the stateless half for payloads of a known length, with the CRC
//! computed by superposition (replay's reader checks every input frame with it).

pub mod check;
pub mod crc;
pub mod fixed_len;
pub mod profile;
pub mod sender;

pub use check::{E2eChecker, E2eStatus};
pub use fixed_len::FixedLenVerifier;
pub use profile::{E2eError, E2eSpec, Profile};
pub use sender::E2eSender;
