//! Buses the runtime reads and writes: SocketCAN with link-loss recovery, the in-memory bus of
//! the simulation and the tests, and the bounded transmit queue both use.

pub mod link;
pub mod mem_iface;
pub mod membus;
pub mod socketcan;
pub mod tx_queue;
