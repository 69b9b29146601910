//! `sim/control` of the `spoac sim` process loop, in-process: reset the kitchen to
//! a variant without restarting, schedule faults relative to now, read the ground
//! truth, and refuse bad requests without changing anything.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use spoac_ipc_schema::{Role, Transport};
use spoac_roles::Role as _;
use spoac_roles::sim::{Pacing, SimOptions, SimRole};
use spoac_sim::GroundTruth;

#[test]
fn sim_control_resets_the_kitchen_injects_faults_and_answers_the_truth() {
    use spoac_ipc_schema::docs::{SimRequest, SimResponse};
    use spoac_roles::sim::SimControl;

    let group = format!("perception-ctl-{}", std::process::id());
    let options = SimOptions { pacing: Pacing::Realtime, ..SimOptions::default() };
    let stop = Arc::new(AtomicBool::new(false));
    let sim = {
        let (group, stop) = (group.clone(), Arc::clone(&stop));
        std::thread::spawn(move || {
            let transport = Transport::open(&group, SimRole::TRANSPORT).unwrap();
            let mut out = Vec::new();
            let report = SimRole::open(options, &transport)
                .and_then(|sim| sim.serve_to(&stop, &mut out))
                .map_err(|e| format!("{e:#?}"));
            (report, String::from_utf8(out).unwrap())
        })
    };
    let transport = Transport::open(&group, Role::Cli).unwrap();
    let control = SimControl::open(&transport).unwrap();
    let timeout = Duration::from_secs(10);
    // The first request may come before the sim serves: retry a bounded number of times.
    let mut truth = None;
    for _ in 0..50 {
        match control.ask(&SimRequest::Truth, Duration::from_millis(200)) {
            Ok(SimResponse::Truth { json, .. }) => {
                truth = Some(serde_json::from_str::<GroundTruth>(&json).unwrap());
                break;
            }
            Ok(other) => panic!("{other:?}"),
            Err(_) if !sim.is_finished() => {}
            Err(e) => panic!("{e}; sim: {:?}", sim.join().unwrap()),
        }
    }
    let truth = truth.expect("the sim answers sim/control");
    assert_eq!(truth.layout, "make-drink");

    let reset = SimRequest::Reset {
        layout: "cups=2,cup2=Sideboard,juice=no,hold=cup1:left".into(),
        seed: 5,
        noise_m: 0.0,
        dropout: 0.0,
        faults: "move:cup2:Stove@0s".into(),
    };
    let SimResponse::Done { tick: reset_tick } = control.ask(&reset, timeout).unwrap() else { panic!("reset refused") };
    assert!(reset_tick >= truth.tick, "the clock runs on");
    std::thread::sleep(Duration::from_millis(300));
    let SimResponse::Truth { json, .. } = control.ask(&SimRequest::Truth, timeout).unwrap() else { panic!() };
    let truth: GroundTruth = serde_json::from_str(&json).unwrap();
    assert_eq!(truth.layout, "variant");
    assert_eq!(truth.objects.iter().map(|o| o.id.as_str()).collect::<Vec<_>>(), ["cup1", "cup2"]);
    assert_eq!(truth.object("cup1").unwrap().held_by.as_deref(), Some("leftHand"));
    assert_eq!(truth.object("cup2").unwrap().workspace.as_deref(), Some("Stove"), "moved at the reset");

    let inject = SimRequest::Inject { faults: "hide:cup2@0s-60s".into() };
    assert!(matches!(control.ask(&inject, timeout).unwrap(), SimResponse::Done { .. }));
    std::thread::sleep(Duration::from_millis(200));
    let SimResponse::Truth { json, .. } = control.ask(&SimRequest::Truth, timeout).unwrap() else { panic!() };
    assert!(serde_json::from_str::<GroundTruth>(&json).unwrap().object("cup2").unwrap().hidden);

    // Refusals say why and change nothing.
    let bad = [
        (SimRequest::Inject { faults: "hide:applejuice@0s".into() }, "applejuice"),
        (SimRequest::Inject { faults: "slip@soon".into() }, "column 6"),
        (
            SimRequest::Reset { layout: "cups=3".into(), seed: 0, noise_m: 0.0, dropout: 0.0, faults: String::new() },
            "cups",
        ),
        (
            SimRequest::Reset { layout: "stacked".into(), seed: 0, noise_m: -1.0, dropout: 0.0, faults: String::new() },
            "noise",
        ),
    ];
    for (request, says) in bad {
        match control.ask(&request, timeout).unwrap() {
            SimResponse::Error(message) => assert!(message.contains(says), "{message}"),
            other => panic!("{request:?} accepted: {other:?}"),
        }
    }
    match control.ask_raw(&[0xFF, 0xFF, 0xFF], timeout).unwrap() {
        SimResponse::Error(message) => assert!(message.contains("undecodable"), "{message}"),
        other => panic!("{other:?}"),
    }
    let SimResponse::Truth { json, .. } = control.ask(&SimRequest::Truth, timeout).unwrap() else { panic!() };
    assert_eq!(serde_json::from_str::<GroundTruth>(&json).unwrap().layout, "variant", "still the reset kitchen");

    stop.store(true, Ordering::SeqCst);
    let (report, _out) = sim.join().unwrap();
    report.unwrap();
}
