//! The SocketCAN bus: a [`Port`] on one raw CAN socket (the `socketcan` crate's synchronous
//! socket in non-blocking mode under tokio's `AsyncFd`) and the [`Opener`] that opens it by
//! interface name; [`crate::shell::bus::link`] turns them into the daemon's [`Source`] and [`Sink`]
//! and survives the interface going away.
//!
//! * Kernel filters pass exactly the mapped input IDs; error frames are enabled (all classes),
//!   decoded (bus-off, error-passive, error-warning, restarted, …) and reported as
//!   [`BusEvent::ErrorFrame`]. Every (re)open applies them again.
//! * Receive timestamps come from the socket (SO_TIMESTAMPNS: the kernel's arrival time);
//!   the link moves them onto the monotonic basis.
//! * A CAN FD socket is opened only when a DBC message needs FD (more than 8 bytes).
//! * The reader waits for readability *or an error*: when the interface is unregistered the
//!   kernel sets the socket's pending error (ENODEV) and reports it with EPOLLERR alone, which a
//!   reader registered only for readability never sees. Every read first takes the pending
//!   error, so the loss surfaces at once.
//! * An open on an interface that exists but is down succeeds in the kernel with a pending
//!   ENETDOWN; it is treated as a failed open (the link keeps backing off) rather than as up.
//!
//! [`Source`]: crate::gateway::event::Source
//! [`Sink`]: crate::gateway::event::Sink

use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::time::{Duration, SystemTime};

use socketcan::errors::ControllerProblem;
use socketcan::{
    CanAnyFrame, CanDataFrame, CanError, CanFdFrame, CanFilter, CanFrame, EmbeddedFrame,
    ExtendedId, Id, Socket, SocketOptions, StandardId,
};
use tokio::io::unix::AsyncFd;
use tokio::io::Interest;

use crate::codec::frame::{CanId, Frame};
use crate::gateway::event::{BusEvent, BusState};
use crate::shell::bus::link::{self, LinkOptions, LinkSink, LinkSource, Opener, Port, Received};

/// How to open and run the bus.
#[derive(Debug, Clone)]
pub struct BusOptions {
    /// Interface name (`can0`, `vcan0`).
    pub interface: String,
    /// Input IDs the kernel filter passes.
    pub input_ids: Vec<CanId>,
    /// Open a CAN FD socket.
    pub fd: bool,
    /// Tick period.
    pub tick: Duration,
    /// First reopen delay.
    pub backoff_initial: Duration,
    /// Longest reopen delay.
    pub backoff_max: Duration,
    /// Send attempts per frame on ENOBUFS.
    pub tx_attempts: u32,
}

/// The receiving half of the SocketCAN bus.
pub type CanSource = LinkSource<CanOpener>;
/// The sending half of the SocketCAN bus.
pub type CanSink = LinkSink<CanPort>;

/// Opens the configured interface by name, with its filters and options.
#[derive(Debug)]
pub struct CanOpener {
    interface: String,
    filters: Vec<CanFilter>,
    fd: bool,
}

/// A classic or an FD socket (synchronous, non-blocking).
#[derive(Debug)]
enum RawSocket {
    Classic(socketcan::CanSocket),
    Fd(socketcan::CanFdSocket),
}

impl AsRawFd for RawSocket {
    fn as_raw_fd(&self) -> RawFd {
        match self {
            RawSocket::Classic(s) => s.as_raw_fd(),
            RawSocket::Fd(s) => s.as_raw_fd(),
        }
    }
}

/// One open raw CAN socket.
#[derive(Debug)]
pub struct CanPort {
    fd: AsyncFd<RawSocket>,
}

fn to_socketcan_id(id: CanId) -> Option<Id> {
    if id.is_extended() {
        ExtendedId::new(id.raw()).map(Id::Extended)
    } else {
        u16::try_from(id.raw()).ok().and_then(StandardId::new).map(Id::Standard)
    }
}

fn from_socketcan_id(id: Id) -> Option<CanId> {
    match id {
        Id::Standard(s) => CanId::standard(u32::from(s.as_raw())).ok(),
        Id::Extended(e) => CanId::extended(e.as_raw()).ok(),
    }
}

fn input_filters(ids: &[CanId]) -> Vec<CanFilter> {
    ids.iter()
        .map(|id| {
            let (eff, rtr) = (libc_flags::EFF, libc_flags::RTR);
            if id.is_extended() {
                CanFilter::new(id.raw() | eff, libc_flags::EFF_MASK | eff | rtr)
            } else {
                CanFilter::new(id.raw(), libc_flags::SFF_MASK | eff | rtr)
            }
        })
        .collect()
}

impl CanOpener {
    /// The opener of `opts.interface`.
    pub fn new(opts: &BusOptions) -> Self {
        Self {
            interface: opts.interface.clone(),
            filters: input_filters(&opts.input_ids),
            fd: opts.fd,
        }
    }
}

impl Opener for CanOpener {
    type Port = CanPort;

    fn name(&self) -> &str {
        &self.interface
    }

    fn open(&self) -> io::Result<CanPort> {
        let sock = if self.fd {
            let s = socketcan::CanFdSocket::open(&self.interface)?;
            setup(&s, &self.filters)?;
            RawSocket::Fd(s)
        } else {
            let s = socketcan::CanSocket::open(&self.interface)?;
            setup(&s, &self.filters)?;
            RawSocket::Classic(s)
        };
        // Bound to an interface that is down: the kernel leaves ENETDOWN pending.
        if let Some(e) = sock.take_error()? {
            return Err(e);
        }
        // Only readability and errors: sends never wait for writability (they are non-blocking
        // and retried on the tick), so write-space wake-ups would only cost reactor turns.
        #[allow(unsafe_code)]
        // SAFETY: `sock` owns its descriptor, which stays open (and is not replaced) until the
        // AsyncFd that now owns `sock` is dropped, deregistering it first.
        let fd =
            unsafe { AsyncFd::register_with_interest(sock, Interest::READABLE | Interest::ERROR)? };
        Ok(CanPort { fd })
    }
}

impl RawSocket {
    /// Take the socket's pending error (SO_ERROR).
    fn take_error(&self) -> io::Result<Option<io::Error>> {
        match self {
            RawSocket::Classic(s) => s.as_raw_socket().take_error(),
            RawSocket::Fd(s) => s.as_raw_socket().take_error(),
        }
    }

    /// One non-blocking read: the pending error first, then a frame (or `WouldBlock`).
    fn read_now(&self) -> io::Result<Received> {
        if let Some(e) = self.take_error()? {
            return Err(e);
        }
        match self {
            RawSocket::Classic(s) => {
                let (f, ts) = s.read_frame_with_timestamp()?;
                Ok(match f {
                    CanFrame::Data(d) => data_frame(&d, ts),
                    CanFrame::Error(e) => error_frame(&e.into_error()),
                    CanFrame::Remote(_) => Received::Nothing,
                })
            }
            RawSocket::Fd(s) => {
                let (f, ts) = s.read_frame_with_timestamp()?;
                Ok(match f {
                    CanAnyFrame::Normal(d) => data_frame(&d, ts),
                    CanAnyFrame::Fd(fd) => fd_frame(&fd, ts),
                    CanAnyFrame::Error(e) => error_frame(&e.into_error()),
                    CanAnyFrame::Remote(_) => Received::Nothing,
                })
            }
        }
    }

    fn write_now(&self, frame: &Frame) -> io::Result<()> {
        let bad = || io::Error::new(io::ErrorKind::InvalidInput, "frame not representable");
        let id = to_socketcan_id(frame.id()).ok_or_else(bad)?;
        match self {
            RawSocket::Classic(s) => {
                let f = CanDataFrame::new(id, frame.data()).ok_or_else(bad)?;
                s.write_frame(&CanFrame::Data(f))
            }
            RawSocket::Fd(s) if frame.flags.fd => {
                let mut f = CanFdFrame::new(id, frame.data()).ok_or_else(bad)?;
                f.set_brs(frame.flags.brs);
                s.write_frame(&f)
            }
            RawSocket::Fd(s) => {
                let f = CanDataFrame::new(id, frame.data()).ok_or_else(bad)?;
                s.write_frame(&f)
            }
        }
    }
}

impl Port for CanPort {
    async fn recv(&self) -> io::Result<Received> {
        self.fd.async_io(Interest::READABLE | Interest::ERROR, RawSocket::read_now).await
    }

    fn try_send(&self, frame: &Frame) -> io::Result<()> {
        self.fd.get_ref().write_now(frame)
    }
}

fn data_frame(d: &CanDataFrame, ts: SystemTime) -> Received {
    match from_socketcan_id(d.id()).and_then(|id| Frame::new(id, d.data()).ok()) {
        Some(f) => Received::Frame(f, ts),
        None => Received::Nothing,
    }
}

fn fd_frame(d: &CanFdFrame, ts: SystemTime) -> Received {
    match from_socketcan_id(d.id())
        .and_then(|id| Frame::new_fd(id, d.data(), d.is_brs(), d.is_esi()).ok())
    {
        Some(f) => Received::Frame(f, ts),
        None => Received::Nothing,
    }
}

fn error_frame(e: &CanError) -> Received {
    let (what, state, restarted) = describe_error(e);
    Received::Bus(BusEvent::ErrorFrame { what, state, restarted })
}

/// The socket options both socket kinds get: non-blocking, the input filters (or none at all),
/// every error class, and receive timestamps.
fn setup<T: Socket + SocketOptions>(s: &T, filters: &[CanFilter]) -> io::Result<()> {
    s.set_nonblocking(true)?;
    if filters.is_empty() {
        s.set_filter_drop_all()?;
    } else {
        s.set_filters(filters)?;
    }
    s.set_error_filter_accept_all()?;
    s.set_recv_timestamp(true)
}

/// SocketCAN ID flag constants (linux/can.h).
mod libc_flags {
    pub const EFF: u32 = 0x8000_0000;
    pub const RTR: u32 = 0x4000_0000;
    pub const SFF_MASK: u32 = 0x0000_07FF;
    pub const EFF_MASK: u32 = 0x1FFF_FFFF;
}

/// Describe an error frame and the controller state it implies.
pub fn describe_error(e: &CanError) -> (String, Option<BusState>, bool) {
    let state =
        match e {
            CanError::BusOff => Some(BusState::BusOff),
            CanError::ControllerProblem(p) => match p {
                ControllerProblem::ReceiveErrorWarning
                | ControllerProblem::TransmitErrorWarning => Some(BusState::ErrorWarning),
                ControllerProblem::ReceiveErrorPassive
                | ControllerProblem::TransmitErrorPassive => Some(BusState::ErrorPassive),
                ControllerProblem::Active => Some(BusState::ErrorActive),
                _ => None,
            },
            CanError::Restarted => Some(BusState::ErrorActive),
            _ => None,
        };
    (e.to_string(), state, matches!(e, CanError::Restarted))
}

/// Open the bus. Fails (so the daemon exits before READY=1) only if the interface cannot be
/// opened at start: later losses are survived (see [`crate::shell::bus::link`]).
pub fn open(opts: BusOptions) -> io::Result<(CanSource, CanSink)> {
    let link_opts = LinkOptions {
        tick: opts.tick,
        backoff_initial: opts.backoff_initial,
        backoff_max: opts.backoff_max,
        tx_attempts: opts.tx_attempts,
    };
    link::open(CanOpener::new(&opts), link_opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_through_socketcan() {
        for id in [CanId::standard(0x110).unwrap(), CanId::extended(0x18FF_0010).unwrap()] {
            assert_eq!(from_socketcan_id(to_socketcan_id(id).unwrap()), Some(id));
        }
    }

    #[test]
    fn error_frames_map_to_controller_states() {
        assert_eq!(describe_error(&CanError::BusOff).1, Some(BusState::BusOff));
        let passive = CanError::ControllerProblem(ControllerProblem::TransmitErrorPassive);
        assert_eq!(describe_error(&passive).1, Some(BusState::ErrorPassive));
        let (_, state, restarted) = describe_error(&CanError::Restarted);
        assert_eq!((state, restarted), (Some(BusState::ErrorActive), true));
        assert_eq!(describe_error(&CanError::NoAck).1, None);
    }
}
