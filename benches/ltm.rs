//! Long-term memory timing.
//!
//! 1. getActionConfig service time, in process (criterion): the compiled `match`
//!    rules of the shipped library for a rule hit (`grasp` of a burti), a miss
//!    after two rules (`grasp` of a cup) and a super-OAC (`open-complete`).
//!    Target: under 5 µs.
//! 2. getActionConfig round trip to another process, through iceoryx2 against the
//!    real `spoac ltm` and through a Unix socket to a server of the same library,
//!    in the same run — the round trips of `spoac bench rpc`
//!    ([`spoac_bench::rpc::ltm_round_trips`]), printed with full percentiles.
//!
//! `cargo bench --bench ltm` runs both; with `-- --test` or without `--bench`
//! (e.g. `cargo test --benches`) the round trips run only a few requests to check
//! they work. The client busy-polls for the answer on both paths.

use std::hint::black_box;
use std::mem::size_of;

use criterion::Criterion;
use spoac_bench::rpc::{LTM_CASES, RpcConfig, boxed_action_config_request, ltm_round_trips};
use spoac_bench::stats::{Latency, times};
use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse};
use spoac_memory::{BUILTIN_LIBRARY_DIR, Library};

fn library() -> Library {
    Library::load(BUILTIN_LIBRARY_DIR).expect("read the library").into_clean().expect("clean shipped library")
}

fn bench_service_time(c: &mut Criterion) {
    let library = library();
    let mut group = c.benchmark_group("ltm/get_action_config (in process)");
    for (index, (label, ..)) in LTM_CASES.iter().enumerate() {
        let request = boxed_action_config_request(1, index);
        let mut slot = Box::<ActionConfigResponse>::new_uninit();
        group.bench_function(*label, |b| {
            b.iter(|| {
                let response = library.action_config(black_box(&request), &mut slot);
                black_box(response.status)
            })
        });
    }
    group.finish();
}

fn print_row(label: &str, latency: &Latency) {
    let s = latency.summary();
    println!("{label:<44} n={:<6} {} µs (p50 p90 p99 p99.9 max)", s.count, s.micros_row());
}

fn main() {
    // `cargo bench` passes --bench, also with `-- --test` (the quick check).
    let args: Vec<String> = std::env::args().collect();
    let benchmarking = args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test");
    let mut criterion = Criterion::default().configure_from_args();
    bench_service_time(&mut criterion);
    criterion.final_summary();

    let requests = if benchmarking { 20_000 } else { 50 };
    println!();
    println!(
        "getActionConfig round trip to another process (request {} B, response {} B), same run:",
        size_of::<ActionConfigRequest>(),
        size_of::<ActionConfigResponse>()
    );
    let config = RpcConfig {
        exe: env!("CARGO_BIN_EXE_spoac").into(),
        library: BUILTIN_LIBRARY_DIR.into(),
        requests,
        planner_requests: 1,
        warmup: requests / 10,
    };
    let (iceoryx2, uds) = ltm_round_trips(&config).expect("round trips");
    print_row("iceoryx2 (spoac ltm, waitset wake-up)", &iceoryx2);
    print_row("Unix socket (server in a blocking read)", &uds);
    let ratio = iceoryx2.summary().ratio_to(&uds.summary());
    println!("ratio iceoryx2 / UDS: p50 {}, p99 {}, p99.9 {}", times(ratio.p50), times(ratio.p99), times(ratio.p999));
}
