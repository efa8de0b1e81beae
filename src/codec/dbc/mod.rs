//! DBC databases compiled into per-message decode/encode plans.
//!
//! ```
//! use roadmu::codec::dbc::Database;
//! use roadmu::codec::frame::CanId;
//!
//! let text = r#"VERSION ""
//! BS_:
//! BU_: ECU
//! BO_ 256 SPEED: 2 ECU
//!  SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "m/s" ECU
//! "#;
//! let (db, warnings) = Database::from_text(text, "car.dbc").unwrap();
//! assert!(warnings.is_empty());
//! let plan = db.message_by_id(CanId::standard(0x100).unwrap()).unwrap();
//! let speed = plan.signal_index("Speed").unwrap();
//! let mut values = vec![0.0; plan.signal_count()];
//! let present = plan.decode(&[0x10, 0x27], &mut values).unwrap();
//! assert!(present.contains(speed));
//! assert!((values[speed] - 100.0).abs() < 1e-9);
//! let mut payload = [0u8; 2];
//! assert_eq!(plan.encode(&values, &mut payload), Ok(2));
//! assert_eq!(payload, [0x10, 0x27]);
//! ```
//!
//! Loading ([`Database::from_text`]) parses with can-dbc, validates what can-dbc does not
//! (ids, widths, float types, multiplexing, E2E attributes) and reports the DBC line of every
//! problem. The hot path ([`MessagePlan::decode`], [`MessagePlan::encode`]) never looks up
//! names, never allocates and never panics.

pub mod database;
pub mod error;
mod lines;
mod load;
pub mod mux;
pub mod plan;
pub mod signal;
pub mod word;

#[cfg(test)]
mod tests;

pub use database::Database;
pub use error::{DbcError, DecodeError, EncodeError, Warning};
pub use mux::{MuxCondition, SignalSet, MAX_SIGNALS};
pub use plan::{MessagePlan, RangeCheck, RawValues};
pub use signal::{ByteOrder, Conversion, SignalPlan, ValueType};
pub use word::{PayloadWord, WordField};
