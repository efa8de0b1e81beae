//! The gateway's per-frame path with arbitrary frames, times, ticks and bus events against the
//! built-in configuration: it never panics, its counters never decrease, every frame it sends is
//! one of the configured outputs with a valid E2E CRC, and the observer's estimates stay finite
//! or are flagged. The input mixes raw frames with well-formed ones (signal values and alive
//! counters from the fuzzer, encoded through the input encoder) so that the qualifiers, the
//! sample assembly and the observer are reached, not only the drop paths.
#![no_main]

use std::sync::OnceLock;
use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use roadmu::codec::frame::{CanId, Frame};
use roadmu::dynamics::observer::Measurement;
use roadmu::gateway::config::Config;
use roadmu::gateway::counters::Counters;
use roadmu::gateway::event::{BusEvent, BusState, Sink};
use roadmu::gateway::input_encoder::InputEncoder;
use roadmu::gateway::machine::{Gateway, NoTap};

/// The built-in config, and a fresh gateway and input encoder for it: cloned per input
/// (building a gateway designs the roughness estimators' windows, milliseconds per input).
fn pristine() -> &'static (Config, Gateway, InputEncoder) {
    static P: OnceLock<(Config, Gateway, InputEncoder)> = OnceLock::new();
    P.get_or_init(|| {
        let cfg = roadmu::shell::config::builtin().expect("the built-in config is valid");
        let gw = Gateway::new(cfg.clone());
        let enc = InputEncoder::new(&cfg);
        (cfg, gw, enc)
    })
}

/// Checks every frame the gateway sends.
struct CheckingSink<'a> {
    cfg: &'a Config,
    sent: u64,
}

impl Sink for CheckingSink<'_> {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        let out = self
            .cfg
            .outputs
            .iter()
            .find(|o| o.plan.id() == frame.id())
            .expect("the gateway sends only configured outputs");
        if let Some(spec) = out.e2e {
            assert!(
                spec.verify(frame.data()).is_ok(),
                "output {} fails its own E2E",
                out.plan.name()
            );
        }
        self.sent += 1;
        counters.tx_frames += 1;
    }
}

/// The fuzzer's bytes, read front to back; zeros once they run out.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from(self.u8()) | u16::from(self.u8()) << 8
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fn counters_grow(before: &Counters, after: &Counters) -> bool {
    let b =
        [before.frames_accepted, before.frames_dropped(), before.values_rejected, before.timeouts];
    let a = [after.frames_accepted, after.frames_dropped(), after.values_rejected, after.timeouts];
    b.iter().zip(a.iter()).all(|(x, y)| y >= x)
}

fuzz_target!(|data: &[u8]| {
    let (cfg, gw, enc) = pristine();
    let mut gw = gw.clone();
    let mut enc = enc.clone();
    let mut sink = CheckingSink { cfg, sent: 0 };
    let mut bytes = Bytes(data);
    let mut t = Duration::from_secs(1_700_000_000);
    let mut m = Measurement::<4>::default();
    let mut frames = Vec::new();
    let mut fed = 0u64;
    while !bytes.is_empty() && fed < 20_000 {
        let before = gw.counters().clone();
        // Time moves by 0..65 ms in µs steps, or back a little (time-reversed frames).
        let dt = Duration::from_micros(u64::from(bytes.u16()));
        match bytes.u8() % 8 {
            0 => t = t.saturating_sub(dt / 16),
            _ => t += dt,
        }
        match bytes.u8() % 6 {
            // A raw frame: any id of the config's inputs (or not), any length and bytes.
            0 => {
                let pick = bytes.u8() as usize;
                let id = match cfg.inputs.get(pick % (cfg.inputs.len() + 1)) {
                    Some(i) => i.plan.id(),
                    None => CanId::standard(u32::from(bytes.u8()) * 8 % 0x800).unwrap(),
                };
                let len = usize::from(bytes.u8() % 9);
                let payload: Vec<u8> = (0..len).map(|_| bytes.u8()).collect();
                if let Ok(f) = Frame::new(id, &payload) {
                    gw.on_frame(t, &f, &mut sink, &mut NoTap);
                    fed += 1;
                }
            }
            // One well-formed sample: every input message, values from the fuzzer.
            1..=3 => {
                let v = |b: &mut Bytes| f64::from(b.u16() as i16) / 256.0;
                m.vehicle_speed_m_s = v(&mut bytes).abs() * 4.0;
                m.engine_speed_rad_s = v(&mut bytes).abs() * 8.0;
                m.engine_torque_n_m = v(&mut bytes) * 4.0;
                for c in m.corners.iter_mut() {
                    c.sprung_disp_m = v(&mut bytes) / 100.0;
                    c.sprung_vel_m_s = v(&mut bytes) / 10.0;
                    c.unsprung_vel_m_s = v(&mut bytes) / 10.0;
                    c.wheel_speed_rad_s = m.vehicle_speed_m_s / 0.3 + v(&mut bytes) / 10.0;
                    c.wheel_torque_n_m = v(&mut bytes) * 4.0;
                }
                frames.clear();
                enc.encode(&m, &mut frames);
                // Drop or repeat one frame now and then.
                let skip = bytes.u8() as usize;
                for (k, f) in frames.iter().enumerate() {
                    if k == skip {
                        continue;
                    }
                    gw.on_frame(t, f, &mut sink, &mut NoTap);
                    fed += 1;
                    if k + 32 == skip {
                        gw.on_frame(t, f, &mut sink, &mut NoTap);
                        fed += 1;
                    }
                }
            }
            4 => gw.on_tick(t, &mut sink, &mut NoTap),
            _ => {
                let event = match bytes.u8() % 4 {
                    0 => BusEvent::Down { reason: "fuzz".into() },
                    1 => BusEvent::Up,
                    2 => BusEvent::ErrorFrame {
                        what: "fuzz".into(),
                        state: Some(BusState::ErrorPassive),
                        restarted: false,
                    },
                    _ => BusEvent::ErrorFrame { what: "fuzz".into(), state: None, restarted: true },
                };
                gw.on_bus(&event);
            }
        }
        assert!(counters_grow(&before, gw.counters()), "a counter went down");
        gw.drain_notices(|_, _| {});
    }
    let c = gw.counters();
    assert!(c.frames_accepted + c.frames_dropped() <= fed, "more frames counted than fed");
    assert_eq!(c.tx_frames, sink.sent, "every sent frame counted once");
    for e in &gw.estimate().corners {
        let valid = gw.reasons().iter().any(|r| r.is_valid());
        if valid {
            assert!(e.road_m.is_finite() || e.validity != Default::default(), "non-finite valid ζ̂");
        }
    }
});
