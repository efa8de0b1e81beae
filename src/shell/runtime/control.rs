//! Process signals turned into runtime events: SIGTERM and SIGINT → `Shutdown(Signal)`,
//! SIGHUP → `Reload` with the freshly read and validated configuration (or the reason it was
//! refused: the daemon keeps running on the old one).
//!
//! The runtime reads these from a channel, so a test injects the same events by sending on it
//! ("shutdown via an injected signal") and no test has to signal its own process.

use nix::sys::signal::{SigSet, Signal};
use tokio::signal::unix::{signal, SignalKind};
use tokio::sync::mpsc;

use crate::gateway::config::Config;
use crate::gateway::event::{Event, ShutdownReason};

/// Sender half of the control channel (signals, tests).
pub type ControlSender = mpsc::UnboundedSender<Event>;
/// Receiver half, read by the runtime.
pub type ControlReceiver = mpsc::UnboundedReceiver<Event>;

/// A new control channel.
pub fn channel() -> (ControlSender, ControlReceiver) {
    mpsc::unbounded_channel()
}

/// The signals the runtime turns into events.
fn control_signals() -> SigSet {
    let mut set = SigSet::empty();
    for s in [Signal::SIGTERM, Signal::SIGINT, Signal::SIGHUP] {
        set.add(s);
    }
    set
}

/// Block SIGTERM, SIGINT and SIGHUP in the calling thread (and the threads it starts): one that
/// arrives stays pending instead of killing the process with the default action. Called first
/// thing in `main`, before the configuration is read (tens of milliseconds) and the handlers
/// can exist; [`spawn_signal_forwarder`] unblocks them once its handlers are installed, so a
/// SIGTERM at any time after `main` starts gives the clean exit and its summary.
pub fn hold_signals() -> nix::Result<()> {
    control_signals().thread_block()
}

/// Undo [`hold_signals`] (for commands without handlers: a pending signal then takes its
/// default action, as if it had never been held).
pub fn release_signals() {
    // Unblocking a valid set in the calling thread cannot fail (EINVAL is for a bad `how`).
    let _ = control_signals().thread_unblock();
}

/// Install handlers for SIGTERM, SIGINT and SIGHUP and forward them on `tx` from a task on the
/// current runtime. `reload` reads and validates the configuration again; it runs on SIGHUP.
///
/// The handlers are installed before this returns, then the signals held since `main`
/// ([`hold_signals`]) are released: one that arrived meanwhile is delivered to them now.
pub fn spawn_signal_forwarder<F>(tx: ControlSender, reload: F) -> std::io::Result<()>
where
    F: Fn() -> anyhow::Result<Config> + Send + 'static,
{
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    let mut hup = signal(SignalKind::hangup())?;
    release_signals();
    tokio::spawn(async move {
        loop {
            let event = tokio::select! {
                _ = term.recv() => Event::Shutdown(ShutdownReason::Signal),
                _ = int.recv() => Event::Shutdown(ShutdownReason::Signal),
                _ = hup.recv() => match reload() {
                    Ok(cfg) => Event::Reload(Ok(Box::new(cfg))),
                    Err(e) => Event::Reload(Err(format!("{e:#}"))),
                },
            };
            let stop = matches!(event, Event::Shutdown(_));
            if tx.send(event).is_err() || stop {
                break;
            }
        }
    });
    Ok(())
}
