use super::crossbeam::crossbeam_cell;
use super::*;
use crate::payload::Payload1K;

#[test]
fn sizes_parse_in_their_spellings_and_reject_others() {
    assert_eq!(Size::parse("64").unwrap(), Size::B64);
    assert_eq!(Size::parse("64B").unwrap(), Size::B64);
    assert_eq!(Size::parse("1KiB").unwrap(), Size::K1);
    assert_eq!(Size::parse("1024").unwrap(), Size::K1);
    assert_eq!(Size::parse("16K").unwrap(), Size::K16);
    assert_eq!(Size::parse("snapshot").unwrap(), Size::Snapshot);
    assert_eq!(Size::parse("empty-snapshot").unwrap(), Size::EmptySnapshot);
    let err = Size::parse("100").unwrap_err().to_string();
    assert!(err.contains("\"100\"") && err.contains("64KiB"), "{err}");
}

#[test]
fn lists_name_the_option_and_the_bad_item() {
    let err = parse_list("--paths", "uds,zmq", PathKind::parse).unwrap_err().to_string();
    assert!(err.starts_with("--paths:") && err.contains("\"zmq\""), "{err}");
    assert!(parse_list("--modes", " , ", Mode::parse).unwrap_err().to_string().contains("empty"));
    assert_eq!(parse_list("--modes", "busy, event", Mode::parse).unwrap(), vec![Mode::Busy, Mode::Event]);
}

#[test]
fn crossbeam_cell_measures_every_sample_in_both_modes() {
    for mode in Mode::ALL {
        let plan = Plan { warmup: 5, samples: 50, gap_ns: 0, realtime: false };
        let latency = crossbeam_cell::<Payload1K>(mode, &plan).unwrap();
        assert_eq!(latency.count(), 50);
    }
}
