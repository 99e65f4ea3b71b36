//! The reply gate against a real DDS participant (run in a private network namespace, as the
//! whole workspace's tests are): a reply to a client whose reader is not discovered waits for
//! that reader, and gives up after its limit.

use std::time::{Duration, Instant};

use epc_ros::reply::{ReplyGate, ReplyWait};
use ros2_client::dds::rustdds::{no_key::DataReaderCdr, DomainParticipant, QosPolicyBuilder, RTPSEntity, TopicKind};
use ros2_client::gid::Gid;
use ros2_client::request_id::RmwRequestId;

fn participant() -> DomainParticipant {
    DomainParticipant::new(0).expect("a DDS participant (run inside launch_scripts/netns_run.sh)")
}

/// `client` creates a reader on `reply_topic`, as a service client's reply reader.
fn reply_reader(client: &DomainParticipant, reply_topic: &str) -> DataReaderCdr<String> {
    let qos = QosPolicyBuilder::new()
        .reliability(ros2_client::dds::rustdds::policy::Reliability::Reliable {
            max_blocking_time: ros2_client::dds::rustdds::Duration::from_millis(100),
        })
        .build();
    let topic =
        client.create_topic(reply_topic.into(), "std_msgs::msg::dds_::String_".into(), &qos, TopicKind::NoKey).unwrap();
    client.create_subscriber(&qos).unwrap().create_datareader_no_key_cdr::<String>(&topic, None).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reply_waits_until_its_readers_participant_discovered_it() {
    let (server, client) = (participant(), participant());
    let name = format!("/epc_reply_gate_{}", std::process::id());
    let gate = ReplyGate::service(server.clone(), &name).with_wait(Duration::from_secs(20));
    // A client whose reply reader appears now: the server learns of it over discovery, which
    // takes a while; the gate lets the reply go once it has.
    let reader = reply_reader(&client, &format!("rr{name}Reply"));
    let id = RmwRequestId { writer_gid: Gid::from(reader.guid()), sequence_number: 1 };
    let known_before = server.discovered_readers().iter().any(|r| r.reader_proxy.remote_reader_guid == reader.guid());
    let outcome = gate.service_reply(&id).await;
    assert!(server.discovered_readers().iter().any(|r| r.reader_proxy.remote_reader_guid == reader.guid()));
    match outcome {
        ReplyWait::Waited(d) => assert!(!known_before && d < Duration::from_secs(20), "{d:?}"),
        ReplyWait::Known => assert!(known_before),
        ReplyWait::TimedOut(d) => panic!("the client's reader was not discovered in {d:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reply_to_an_unknown_reader_goes_out_after_the_limit() {
    let server = participant();
    let name = format!("/epc_reply_gate_gone_{}", std::process::id());
    let gate = ReplyGate::service(server, &name).with_wait(Duration::from_millis(300));
    // A reader GUID no participant has (entity kind 0x04: a reader).
    let mut gone = [7u8; 16];
    gone[12..].copy_from_slice(&[0, 0, 0x15, 0x04]);
    let id = RmwRequestId { writer_gid: Gid::from(gone), sequence_number: 1 };
    let start = Instant::now();
    let outcome = gate.service_reply(&id).await;
    assert!(matches!(outcome, ReplyWait::TimedOut(_)), "{outcome:?}");
    assert!(start.elapsed() >= Duration::from_millis(300) && start.elapsed() < Duration::from_secs(5));
}
