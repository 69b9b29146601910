//! The request/response benchmark's section, with the timed waits.

use serde_json::json;
use spoac_plot::distribution_plot;

use super::{Section, curve, ratio_json, summary_json, table_header, table_row};
use crate::rpc::{RpcService, TimedWait};
use crate::stats::times;

/// The request/response benchmark's section, with the timed-wait measurements.
pub fn rpc_section(services: &[RpcService], waits: &[TimedWait], requests: usize, warmup: usize) -> Section {
    let mut text = format!(
        "spoac bench rpc: round trips (client busy-polls on CPU 0, servers sleep on CPU 1), n recorded per row after {warmup} warm-up ({requests} requested for getActionConfig)\n\n"
    );
    text.push_str(&format!(
        "{:<16} {:<9} {:>7} | {:>9} {:>9} {:>9} {:>9} {:>9} (µs) | {:>9}  server\n",
        "service", "path", "n", "p50", "p90", "p99", "p99.9", "max", "/uds p50"
    ));
    let mut markdown = String::from(
        "Round trips from a client that busy-polls for the answer (CPU 0) to a server process that sleeps \
         until a request arrives (CPU 1). The socket baseline copies the same `#[repr(C)]` request and \
         response bytes (no encoding) through a `SOCK_STREAM` socket.\n\n",
    );
    markdown.push_str(&table_header(&["service", "path", "server"], &["÷ uds"]));
    let mut json_services = Vec::new();
    let mut curves = Vec::new();
    for service in services {
        let baseline = service.paths.iter().find(|p| p.transport == "uds").map(|p| p.latency.summary());
        let mut paths = Vec::new();
        for path in &service.paths {
            let s = path.latency.summary();
            let ratio = baseline.filter(|_| path.transport != "uds").map(|b| s.ratio_to(&b));
            let r = ratio.map_or("—".to_owned(), |r| times(r.p50));
            text.push_str(&format!(
                "{:<16} {:<9} {:>7} | {} (µs) | {:>9}  {}\n",
                service.name,
                path.transport,
                s.count,
                s.micros_row(),
                r,
                path.server
            ));
            markdown.push_str(&table_row(
                &[service.name.to_owned(), format!("`{}`", path.transport), path.server.clone()],
                &s,
                &[r],
            ));
            paths.push(json!({
                "transport": path.transport,
                "server": path.server,
                "round_trip_ns": summary_json(&s),
                "ratio_vs_uds": ratio_json(ratio),
            }));
            curves.push(curve(format!("{} {}", service.name, path.transport), &path.latency, path.transport == "uds"));
        }
        text.push_str(&format!(
            "  {}: request {} B, response {} B; {}\n",
            service.name, service.request_bytes, service.response_bytes, service.note
        ));
        json_services.push(json!({
            "service": service.name,
            "request_bytes": service.request_bytes,
            "response_bytes": service.response_bytes,
            "paths": paths,
            "note": service.note,
        }));
    }
    markdown.push('\n');
    for service in services {
        markdown.push_str(&format!(
            "* {}: request {} B, response {} B. {}\n",
            service.name, service.request_bytes, service.response_bytes, service.note
        ));
    }
    text.push_str("\ntimed waits with nothing to wake them (how long they really sleep):\n");
    markdown.push_str("\nTimed waits with nothing to wake them — how long they really sleep:\n\n");
    markdown.push_str(&table_header(&["wait", "timeout"], &[]));
    let mut json_waits = Vec::new();
    for wait in waits {
        let s = wait.slept.summary();
        let timeout = format!("{} ms", wait.timeout.as_millis());
        text.push_str(&format!("  {:<46} {:>6} → {} (µs)\n", wait.what, timeout, s.micros_row()));
        markdown.push_str(&table_row(&[format!("`{}`", wait.what), timeout], &s, &[]));
        json_waits.push(
            json!({ "wait": wait.what, "timeout_ns": wait.timeout.as_nanos() as u64, "slept_ns": summary_json(&s) }),
        );
    }
    markdown.push_str(
        "\n`Listener::timed_wait` blocks in a socket receive with `SO_RCVTIMEO`, which the kernel counts in \
         jiffies (CONFIG_HZ; 250 here = 4 ms): it sleeps about one to two jiffies longer than asked. The \
         waitset uses epoll's timeout and sleeps about what was asked.\n",
    );
    let plot = distribution_plot("request/response round trip", &curves);
    Section {
        title: "Request/response round trips".into(),
        text,
        markdown,
        json: json!({ "bench": "rpc", "requests": requests, "warmup": warmup, "services": json_services, "timed_waits": json_waits }),
        plots: vec![("rpc.svg".to_owned(), plot.render())],
    }
}
