//! Service and action replies that wait until the requester's reply reader is known.
//!
//! A ROS 2 reply is a volatile sample on the reply topic: written before our reply writer has
//! matched the requester's reply reader, it is never delivered, and the requester waits for
//! ever. The request itself is no guarantee that the reader is known: a DDS participant
//! announces its writers and its readers on two separate discovery (SEDP) streams, so RustDDS
//! can have the requester's request writer, and take its request, while the requester's reply
//! reader is still unknown. Measured (cep_controller's `open_mechanism`, an rclpy client created
//! before the node starts, two busy loops beside it): rclpy's reply reader was discovered 1.2 s
//! after its request writer, and 1 goal of 12 never got its answer. rmw_fastrtps's servers
//! wait for the same reason: they hold a reply until its writer has matched the reader the
//! request names.
//!
//! So we hold each reply until the participant has discovered the reader it goes to (at most
//! [`REPLY_READER_WAIT`], then the reply is written anyway, with a warning):
//! - a service request names it: rmw_fastrtps (rclpy, rclcpp, the ros2 CLI) puts the GUID of
//!   the client's reply reader in the request's sample identity; other clients (ros2-client's
//!   own) put their request writer's GUID there, and then any reader of that participant on
//!   the reply topic will do;
//! - an action goal does not show us its request id (ros2-client's `AsyncActionServer` keeps it
//!   private), so the goal's answer waits until every participant with a writer on one of the
//!   action's three request topics (send_goal, cancel_goal, get_result) has a reader on all
//!   three reply topics. An action client creates all six together; the result and cancel
//!   answers, which come later, are covered too.
//!
//! A reader just discovered is matched to our writer a moment later by another thread of
//! RustDDS (2 ms measured); a reply that had to wait is held [`MATCH_MARGIN`] more.

use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::{DomainParticipant, GUID};
use ros2_client::request_id::RmwRequestId;

/// How long a reply waits for its reader before it is written anyway.
pub const REPLY_READER_WAIT: Duration = Duration::from_secs(5);
/// How long a reply that had to wait is held after its reader was discovered.
pub const MATCH_MARGIN: Duration = Duration::from_millis(50);
const POLL: Duration = Duration::from_millis(10);

/// One discovered remote endpoint: its GUID and its DDS topic name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Endpoint {
    pub guid: GUID,
    pub topic: String,
}

/// Whether the reader a service reply to `requester` goes to is among `readers`.
/// `requester` is the GUID of the request id: a reader (rmw_fastrtps: the reply reader itself)
/// or a writer (the request writer: then any reader of its participant on `reply_topic`).
pub fn service_reader_known(requester: GUID, reply_topic: &str, readers: &[Endpoint]) -> bool {
    if requester.entity_id.entity_kind.is_reader() {
        readers.iter().any(|r| r.guid == requester)
    } else {
        readers.iter().any(|r| r.guid.prefix == requester.prefix && r.topic == reply_topic)
    }
}

/// Whether every participant with a writer on one of `request_topics` has a reader on each of
/// `reply_topics` (vacuously true when there is no requester).
pub fn requesters_known(
    request_topics: &[String],
    reply_topics: &[String],
    writers: &[Endpoint],
    readers: &[Endpoint],
) -> bool {
    writers
        .iter()
        .filter(|w| request_topics.contains(&w.topic))
        .all(|w| reply_topics.iter().all(|t| readers.iter().any(|r| r.guid.prefix == w.guid.prefix && &r.topic == t)))
}

/// The DDS request and reply topics of the three services of the action named `dds_action`
/// (`/ns/open_mechanism`), in the order send_goal, cancel_goal, get_result.
pub fn action_topics(dds_action: &str) -> (Vec<String>, Vec<String>) {
    let topics = |kind: &str, suffix: &str| {
        ["send_goal", "cancel_goal", "get_result"]
            .iter()
            .map(|s| format!("{kind}{dds_action}/_action/{s}{suffix}"))
            .collect()
    };
    (topics("rq", "Request"), topics("rr", "Reply"))
}

/// What a reply waited for, for the log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplyWait {
    /// The reader was known when the reply was ready.
    Known,
    /// The reader was discovered after this wait.
    Waited(Duration),
    /// Not discovered within this wait ([`REPLY_READER_WAIT`]); the reply was written anyway.
    TimedOut(Duration),
}

impl ReplyWait {
    /// Log what the reply to `what` waited for: a wait at debug level, a timeout as a warning.
    pub fn report(self, logger: &crate::log::Logger, what: &str) {
        match self {
            ReplyWait::Known => {}
            ReplyWait::Waited(d) => logger.debug(&format!("{what}: reply held {} ms until its reader was discovered", d.as_millis())),
            ReplyWait::TimedOut(d) => logger.warn(&format!(
                "{what}: the requester's reply reader was not discovered in {:.1} s; replying anyway (the reply may be lost)",
                d.as_secs_f64()
            )),
        }
    }
}

/// The reply topics of one service or action of ours, and the participant that discovers
/// their readers.
#[derive(Clone)]
pub struct ReplyGate {
    participant: DomainParticipant,
    request_topics: Vec<String>,
    reply_topics: Vec<String>,
    wait: Duration,
}

impl ReplyGate {
    /// A service whose DDS name is `dds_service` (`/ns/node/reset`, without `rq`/`rr`).
    pub fn service(participant: DomainParticipant, dds_service: &str) -> Self {
        Self {
            participant,
            request_topics: vec![format!("rq{dds_service}Request")],
            reply_topics: vec![format!("rr{dds_service}Reply")],
            wait: REPLY_READER_WAIT,
        }
    }

    /// An action whose DDS name is `dds_action` (`/ns/open_mechanism`, without `rq`/`rr`).
    pub fn action(participant: DomainParticipant, dds_action: &str) -> Self {
        let (request_topics, reply_topics) = action_topics(dds_action);
        Self { participant, request_topics, reply_topics, wait: REPLY_READER_WAIT }
    }

    /// The same gate with another limit on the wait (instead of [`REPLY_READER_WAIT`]).
    pub fn with_wait(mut self, wait: Duration) -> Self {
        self.wait = wait;
        self
    }

    fn readers(&self) -> Vec<Endpoint> {
        discovered_readers(&self.participant)
    }

    fn writers(&self) -> Vec<Endpoint> {
        self.participant
            .discovered_writers()
            .into_iter()
            .map(|w| Endpoint {
                guid: w.writer_proxy.remote_writer_guid,
                topic: w.publication_topic_data.topic_name.clone(),
            })
            .collect()
    }

    /// Wait until the reader of the reply to service request `id` is known.
    pub async fn service_reply(&self, id: &RmwRequestId) -> ReplyWait {
        let requester = GUID::from(id.writer_gid);
        self.wait(|| service_reader_known(requester, &self.reply_topics[0], &self.readers())).await
    }

    /// Wait until every requester of the action has its three reply readers known.
    pub async fn action_replies(&self) -> ReplyWait {
        self.wait(|| requesters_known(&self.request_topics, &self.reply_topics, &self.writers(), &self.readers())).await
    }

    async fn wait(&self, known: impl Fn() -> bool) -> ReplyWait {
        if known() {
            return ReplyWait::Known;
        }
        let start = Instant::now();
        while start.elapsed() < self.wait {
            tokio::time::sleep(POLL).await;
            if known() {
                tokio::time::sleep(MATCH_MARGIN).await;
                return ReplyWait::Waited(start.elapsed());
            }
        }
        ReplyWait::TimedOut(start.elapsed())
    }
}

/// The remote readers `participant` has discovered, with their topics.
fn discovered_readers(participant: &DomainParticipant) -> Vec<Endpoint> {
    participant
        .discovered_readers()
        .into_iter()
        .map(|r| Endpoint {
            guid: r.reader_proxy.remote_reader_guid,
            topic: r.subscription_topic_data.topic_name().clone(),
        })
        .collect()
}

/// The remote readers our participant has discovered on one topic: what a one-shot message (a
/// pick) reaches when it is written. A reader the participant has not discovered yet does not get
/// a volatile sample written now, even when the reader's side already lists our writer.
#[derive(Clone)]
pub struct TopicReaders {
    participant: DomainParticipant,
    dds_topic: String,
}

impl TopicReaders {
    /// `dds_topic`: the DDS name (`rt/ns/clicked_point`).
    pub fn new(participant: DomainParticipant, dds_topic: String) -> Self {
        Self { participant, dds_topic }
    }

    pub fn count(&self) -> usize {
        discovered_readers(&self.participant).iter().filter(|r| r.topic == self.dds_topic).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // RTPS entity kinds (RTPS 2.3, 9.3.1.2): user-defined reader / writer without key.
    const READER: u8 = 0x04;
    const WRITER: u8 = 0x03;

    fn guid(participant: u8, entity: u8, kind: u8) -> GUID {
        let mut b = [participant; 16];
        b[12..].copy_from_slice(&[0, 0, entity, kind]);
        GUID::from_bytes(b)
    }
    fn reader(participant: u8, entity: u8, topic: &str) -> Endpoint {
        Endpoint { guid: guid(participant, entity, READER), topic: topic.into() }
    }
    fn writer(participant: u8, entity: u8, topic: &str) -> Endpoint {
        Endpoint { guid: guid(participant, entity, WRITER), topic: topic.into() }
    }

    const REPLY: &str = "rr/ns/srvReply";

    #[test]
    fn a_service_reply_named_by_its_reader_waits_for_that_reader_only() {
        // rmw_fastrtps: the request id's GUID is the client's reply reader.
        let client_reader = guid(1, 0x15, READER);
        assert!(!service_reader_known(client_reader, REPLY, &[]));
        // Another reader of the same participant on the same topic is not the one.
        assert!(!service_reader_known(client_reader, REPLY, &[reader(1, 0x16, REPLY)]));
        assert!(!service_reader_known(client_reader, REPLY, &[reader(2, 0x15, REPLY)]));
        assert!(service_reader_known(client_reader, REPLY, &[reader(2, 0x15, REPLY), reader(1, 0x15, REPLY)]));
    }

    #[test]
    fn a_service_reply_named_by_a_writer_waits_for_a_reader_of_its_participant_on_the_reply_topic() {
        // ros2-client's Enhanced mapping: the request id's GUID is the client's request writer.
        let request_writer = guid(1, 0x14, WRITER);
        assert!(!service_reader_known(request_writer, REPLY, &[reader(1, 0x15, "rr/ns/otherReply")]));
        assert!(!service_reader_known(request_writer, REPLY, &[reader(2, 0x15, REPLY)]));
        assert!(service_reader_known(request_writer, REPLY, &[reader(1, 0x15, REPLY)]));
    }

    #[test]
    fn an_action_answers_once_every_requester_has_its_three_reply_readers() {
        let (rq, rr) = action_topics("/ns/act");
        // No requester: nothing to wait for.
        assert!(requesters_known(&rq, &rr, &[writer(1, 1, "rt/ns/other")], &[]));
        let writers = vec![writer(1, 0x14, &rq[0]), writer(1, 0x16, &rq[2])];
        // Two of the three reply readers: not yet.
        let mut readers = vec![reader(1, 0x15, &rr[0]), reader(1, 0x17, &rr[2])];
        assert!(!requesters_known(&rq, &rr, &writers, &readers));
        // The third, but of another participant: not yet.
        readers.push(reader(2, 0x19, &rr[1]));
        assert!(!requesters_known(&rq, &rr, &writers, &readers));
        readers.push(reader(1, 0x19, &rr[1]));
        assert!(requesters_known(&rq, &rr, &writers, &readers));
        // A second client whose readers are not known yet holds the answer back.
        let mut both = writers.clone();
        both.push(writer(3, 0x14, &rq[0]));
        assert!(!requesters_known(&rq, &rr, &both, &readers));
    }

    #[test]
    fn the_action_gate_names_the_topics_ros2_uses() {
        // The DDS names rcl_action and ros2-client give an action's services (as RustDDS logged
        // them for an rclpy client).
        let (rq, rr) = action_topics("/a28/open_mechanism");
        assert_eq!(
            rq,
            [
                "rq/a28/open_mechanism/_action/send_goalRequest",
                "rq/a28/open_mechanism/_action/cancel_goalRequest",
                "rq/a28/open_mechanism/_action/get_resultRequest"
            ]
        );
        assert_eq!(rr[1], "rr/a28/open_mechanism/_action/cancel_goalReply");
    }
}
