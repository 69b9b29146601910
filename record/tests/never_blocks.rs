//! The recorder is a subscriber like any other; this is why it cannot slow the
//! executive down: no topic of the group makes a publisher wait for a slow
//! subscriber — a full subscriber buffer loses its oldest sample instead.

use spoac_ipc_schema::services::{self, Topic};
use spoac_ipc_schema::{CeaEvent, Role, Transport};

fn safe(topic: &Topic<impl ?Sized>) -> (&'static str, bool) {
    (topic.path, topic.safe_overflow)
}

#[test]
fn every_topic_of_the_group_overflows_safely() {
    let topics = [
        safe(&services::CEA_SNAPSHOT),
        safe(&services::CEA_EVENTS),
        safe(&services::CEA_COMMANDS),
        safe(&services::CEA_STATS),
        safe(&services::PLAN_COMMANDS),
        safe(&services::PLAN_EVENTS),
        safe(&services::ROBOT_SENSORS),
        safe(&services::ROBOT_COMMANDS),
    ];
    assert_eq!(topics.len(), spoac_record::channels::RECORDED_TOPICS.len());
    for (path, safe) in topics {
        assert!(safe, "{path}: a slow subscriber could block its publisher");
    }
}

#[test]
fn a_subscriber_that_never_reads_does_not_hold_up_the_publisher() {
    let group = format!("t-never-blocks-{}", std::process::id());
    let transport = Transport::open(&group, Role::Bench).unwrap();
    let slow = transport.subscriber(&services::CEA_EVENTS).unwrap();
    let publisher = transport.publisher(&services::CEA_EVENTS).unwrap();
    let sent = 10 * services::CEA_EVENTS.subscriber_buffer as u64;
    let template =
        spoac_ipc_schema::exact::ExactBytes::decode(&[0; <CeaEvent as spoac_ipc_schema::exact::ExactBytes>::SIZE])
            .map(|e: Box<CeaEvent>| *e)
            .unwrap();
    for sequence in 1..=sent {
        publisher.publish(CeaEvent { sequence, ..template }).expect("a full subscriber refused nothing");
    }
    // The slow reader lost the oldest and kept the newest.
    let mut received = Vec::new();
    while let Some(sample) = slow.receive().unwrap() {
        received.push(sample.sequence);
    }
    assert_eq!(received.len(), services::CEA_EVENTS.subscriber_buffer);
    assert_eq!(received.last(), Some(&sent));
    assert_eq!(received[0], sent - services::CEA_EVENTS.subscriber_buffer as u64 + 1);
}
