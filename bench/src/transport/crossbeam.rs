//! The in-process floor: a bounded crossbeam channel of boxed payloads between
//! two threads pinned to different CPUs.

use std::mem::MaybeUninit;
use std::sync::Arc;
use std::time::Instant;

use super::{BENCH_PRIORITY, MESSAGE_TIMEOUT, Mode, Plan, SENDER_CPU, mismatch, pause, timeout_error};
use crate::BenchError;
use crate::machine::{FifoGuard, PinGuard, monotonic_ns};
use crate::payload::BenchPayload;
use crate::stats::Latency;

pub(super) fn crossbeam_cell<P: BenchPayload>(mode: Mode, plan: &Plan) -> Result<Latency, BenchError> {
    use crossbeam::channel::{TryRecvError, bounded};
    let template: Arc<Box<P>> = Arc::new(P::template());
    let (to_receiver, from_sender) = bounded::<Box<P>>(1);
    let (to_sender, from_receiver) = bounded::<Box<P>>(1);
    let mut first = Box::<P>::new_uninit();
    P::write(&mut first, &template, 0);
    // SAFETY: `write` initialises the whole payload.
    let _ = to_sender.send(unsafe { first.assume_init() });
    let total = plan.total() as u64;
    let gap_ns = plan.gap_ns;
    let realtime = plan.realtime;
    let sender_template = Arc::clone(&template);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let sender = std::thread::Builder::new()
        .name("bench-sender".into())
        .spawn(move || {
            let _pin = PinGuard::pin(SENDER_CPU);
            let _fifo = FifoGuard::new(realtime, BENCH_PRIORITY);
            let _ = ready_tx.send(());
            for sequence in 0..total {
                let Ok(mut boxed) = from_receiver.recv() else { return };
                pause(gap_ns, mode);
                P::write(as_uninit(&mut boxed), &sender_template, sequence);
                boxed.stamp(monotonic_ns());
                if to_receiver.send(boxed).is_err() {
                    return;
                }
            }
        })
        .map_err(|source| BenchError::Io { what: "spawning the crossbeam sender".into(), source })?;
    // Block until the sender has moved to its CPU: it starts on the receiver's
    // (inherited mask and, with `realtime`, inherited SCHED_FIFO), where a
    // spinning receiver of the same priority would never let it run.
    ready_rx.recv_timeout(MESSAGE_TIMEOUT).map_err(|_| timeout_error("crossbeam sender start"))?;
    let mut latency = Latency::new();
    for sequence in 0..total {
        let boxed = match mode {
            Mode::Busy => {
                let start = Instant::now();
                let mut spins = 0u32;
                loop {
                    match from_sender.try_recv() {
                        Ok(boxed) => break boxed,
                        Err(TryRecvError::Empty) => {}
                        Err(TryRecvError::Disconnected) => return Err(timeout_error("crossbeam sender ended")),
                    }
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1 << 16) && start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(timeout_error("crossbeam receiver"));
                    }
                    std::hint::spin_loop();
                }
            }
            Mode::Event => {
                from_sender.recv_timeout(MESSAGE_TIMEOUT).map_err(|_| timeout_error("crossbeam receiver"))?
            }
        };
        let received = monotonic_ns();
        let header = boxed.header();
        if !boxed.verify(&template, sequence) {
            return Err(mismatch("crossbeam", sequence, header));
        }
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
        let _ = to_sender.send(boxed);
    }
    let _ = sender.join();
    Ok(latency)
}

/// Views an initialised box as storage to be rewritten in place.
fn as_uninit<T>(value: &mut Box<T>) -> &mut MaybeUninit<T> {
    // SAFETY: `MaybeUninit<T>` has the layout of `T`; the only writer through it
    // (`BenchPayload::write`) re-initialises the whole value.
    unsafe { &mut *(value.as_mut() as *mut T).cast::<MaybeUninit<T>>() }
}
