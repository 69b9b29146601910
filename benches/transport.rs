//! In-process transport costs (criterion), for the payloads of `spoac bench
//! transport` (64 B and a full `StmSnapshot`, 178.5 KiB):
//!
//! * `copy content`: writing the payload's content into storage — what every path
//!   below pays before it sends, shown alone so it can be subtracted;
//! * `iceoryx2 spoac`: SPOAC's `Transport` in one process — `publish_in_place`
//!   (loan, write in place, send, wake-up notify) then `receive` and drop;
//! * `iceoryx2 raw`: the same on a bare publish/subscribe service (no notify);
//! * `postcard + socketpair`: encode the postcard document, write it to a Unix
//!   stream socketpair, read it back and decode it;
//! * `crossbeam`: send a boxed payload through a bounded channel and receive it.
//!
//! The two-process, two-core figures (the ones the targets are about) come from
//! `spoac bench transport`; this file shows where the time goes inside one
//! process. `cargo bench --bench transport -- --test` runs each once.

use std::hint::black_box;
use std::io::{Read, Write};
use std::mem::MaybeUninit;
use std::os::unix::net::UnixStream;

use criterion::{Criterion, criterion_group, criterion_main};
use iceoryx2::prelude::*;
use spoac_bench::payload::{BenchHeader, BenchPayload, Payload64, encode_frame, frame_capacity};
use spoac_ipc_schema::services::CEA_SNAPSHOT;
use spoac_ipc_schema::{InPlace, Role, StmSnapshot, Transport};

fn group_name(label: &str) -> String {
    format!("cb-{}-{label}", std::process::id())
}

fn bench_payload<P: BenchPayload>(c: &mut Criterion) {
    let template = P::template();
    let mut group = c.benchmark_group(format!("transport in process/{}", P::LABEL));

    let mut storage = Box::<P>::new_uninit();
    group.bench_function("copy content", |b| {
        let mut sequence = 0;
        b.iter(|| {
            sequence += 1;
            P::write(black_box(&mut storage), &template, sequence);
        })
    });

    let transport = Transport::open(&group_name(if P::LABEL == "snapshot" { "s" } else { "b" }), Role::Bench)
        .expect("open the transport");
    let topic = CEA_SNAPSHOT.retyped::<P>();
    let subscriber = transport.subscriber(&topic).expect("subscriber");
    let publisher = transport.publisher(&topic).expect("publisher");
    group.bench_function("iceoryx2 spoac publish_in_place+receive", |b| {
        let mut sequence = 0;
        b.iter(|| {
            sequence += 1;
            publisher
                .publish_in_place(|slot| {
                    P::write(slot, &template, sequence);
                    // SAFETY: `write` initialised the whole payload.
                    unsafe { InPlace::written() }
                })
                .expect("publish");
            let sample = subscriber.receive().expect("receive").expect("a sample");
            black_box(sample.payload().header());
            let _ = subscriber.clear_wakeups();
        })
    });

    let raw_name = ServiceName::new(&format!("spoac/{}/bench/raw", transport.group())).expect("name");
    let raw = transport
        .node()
        .service_builder(&raw_name)
        .publish_subscribe::<P>()
        .history_size(0)
        .subscriber_max_buffer_size(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .expect("raw service");
    let raw_subscriber = raw.subscriber_builder().create().expect("raw subscriber");
    let raw_publisher = raw.publisher_builder().create().expect("raw publisher");
    group.bench_function("iceoryx2 raw loan+write+send+receive", |b| {
        let mut sequence = 0;
        b.iter(|| {
            sequence += 1;
            let mut sample = raw_publisher.loan_uninit().expect("loan");
            P::write(sample.payload_mut(), &template, sequence);
            // SAFETY: `write` initialised the whole payload.
            let sample = unsafe { sample.assume_init() };
            sample.send().expect("send");
            let received = raw_subscriber.receive().expect("receive").expect("a sample");
            black_box(received.payload().header());
        })
    });

    let (mut writer, mut reader) = UnixStream::pair().expect("socketpair");
    let mut doc = P::doc(&template);
    let mut out = vec![0u8; frame_capacity::<P>()];
    let mut input = vec![0u8; frame_capacity::<P>()];
    group.bench_function("postcard encode+socketpair+decode", |b| {
        let mut sequence = 0;
        b.iter(|| {
            sequence += 1;
            P::set_doc_header(&mut doc, BenchHeader { sequence, sent_ns: 0 });
            let len = encode_frame(&doc, &mut out).expect("encode");
            writer.write_all(&out[..len]).expect("write");
            let mut prefix = [0u8; 4];
            reader.read_exact(&mut prefix).expect("read prefix");
            let body = u32::from_le_bytes(prefix) as usize;
            reader.read_exact(&mut input[..body]).expect("read body");
            let decoded: P::Doc<'_> = postcard::from_bytes(&input[..body]).expect("decode");
            black_box(P::doc_header(&decoded));
        })
    });

    let (to, from) = crossbeam::channel::bounded::<Box<P>>(1);
    let mut boxed: Option<Box<P>> = Some({
        let mut first = Box::<P>::new_uninit();
        P::write(&mut first, &template, 0);
        // SAFETY: `write` initialised the whole payload.
        unsafe { first.assume_init() }
    });
    group.bench_function("crossbeam box write+send+recv", |b| {
        let mut sequence = 0;
        b.iter(|| {
            sequence += 1;
            let mut payload = boxed.take().expect("the box is back");
            // SAFETY: rewritten in full by `write` before it is read.
            let slot = unsafe { &mut *(payload.as_mut() as *mut P).cast::<MaybeUninit<P>>() };
            P::write(slot, &template, sequence);
            to.send(payload).expect("send");
            let received = from.recv().expect("recv");
            black_box(received.header());
            boxed = Some(received);
        })
    });
    group.finish();
}

fn transport(c: &mut Criterion) {
    bench_payload::<Payload64>(c);
    bench_payload::<StmSnapshot>(c);
}

criterion_group!(benches, transport);
criterion_main!(benches);
