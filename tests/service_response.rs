//! A service's first response reaches a client whose response reader the server has not
//! matched yet. The bug: an rclpy client's first call right after the graph started
//! sometimes got no answer (a goal response, a parameter service's response): the client
//! sends as soon as it has matched the server's request reader, a rustdds server can take
//! the request before it has processed the discovery of the client's response reader, and
//! its volatile response writer dropped a response written before that match.
//! rmw_fastrtps' servers wait for the match; ours now do too (vendor/README.md).
//!
//! The client here is raw DDS in this process, so the order is not left to chance: it
//! announces its request writer, sends the request once the server's reader has matched
//! it, and only then creates its response reader. The request names that reader as
//! rmw_fastrtps' clients name theirs (the related sample identity). Without the wait the
//! response never arrives; the test also checks that it was written (its source
//! timestamp, the same clock) after the client's reader existed. A call whose request is
//! acknowledged late is made again from a new participant: the server may rightly have
//! stopped waiting before the reader existed.

mod support;

use std::time::{Duration, Instant};

use arm_planner_runtime::ros2_client::dds::rustdds::{
    no_key::{DataReader, DataWriter},
    DataWriterStatus, QosPolicies, RTPSEntity, SampleIdentity, SequenceNumber, StatusEvented,
    Timestamp, TopicKind, WriteOptionsBuilder, GUID,
};
use arm_planner_runtime::{qos, DiscoveryConfig, DiscoveryRange};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use support::domain;
use support::graph::node;

/// How long after the request the client creates its response reader: well past the
/// moment an unwaiting server has answered, and well inside the server's wait
/// (`RESPONSE_MATCH_TIMEOUT`, 1 s).
const READER_DELAY: Duration = Duration::from_millis(300);

/// The latest acknowledgment of the request that still leaves the server's wait room for
/// the reader's discovery. A later one (~0.9 s, at the writer's next heartbeat: 4 of 40
/// runs with the machine loaded) can leave the server giving up before the reader exists:
/// not what is tested, so the call is made again.
const LATEST_ACK: Duration = Duration::from_millis(300);

/// Calls made before one is acknowledged within `LATEST_ACK`.
const ATTEMPTS: usize = 5;

/// RTPS entity kind of a user-defined reader of a topic without a key.
const READER_NO_KEY: u8 = 0x04;

#[derive(Serialize, Clone)]
struct TriggerRequest {
    structure_needs_at_least_one_member: u8,
}

#[derive(Deserialize, Debug)]
struct TriggerResponse {
    success: bool,
    message: String,
}

#[derive(Serialize, Clone)]
struct ListParametersRequest {
    prefixes: Vec<String>,
    depth: u64,
}

#[derive(Deserialize, Debug)]
struct ListParametersResponse {
    // (Its `prefixes` follow; not read.)
    names: Vec<String>,
}

/// Calls the service whose DDS topics are `rq/<service>Request` and `rr/<service>Reply`
/// with the response reader created `READER_DELAY` after the request, and returns the
/// response; fails unless it arrives within 5 s, written after the reader existed.
fn call_with_a_late_reader<Req: Serialize + Clone + 'static, Resp: DeserializeOwned + 'static>(
    d: u16,
    service: &str,
    type_prefix: &str,
    request: Req,
) -> Resp {
    let mut acks = Vec::new();
    for _ in 0..ATTEMPTS {
        match attempt_with_a_late_reader(d, service, type_prefix, request.clone()) {
            Ok(response) => return response,
            Err(acked_after) => acks.push(acked_after),
        }
    }
    panic!("{service} acknowledged no request within {LATEST_ACK:?} in {ATTEMPTS} calls: {acks:?}");
}

/// One call from a new participant: the response, or (without waiting for one) how long
/// the acknowledgment took when it came later than `LATEST_ACK`.
fn attempt_with_a_late_reader<Req: Serialize + 'static, Resp: DeserializeOwned + 'static>(
    d: u16,
    service: &str,
    type_prefix: &str,
    request: Req,
) -> Result<Resp, Duration> {
    let context = DiscoveryConfig {
        domain_id: d,
        range: DiscoveryRange::Localhost,
    }
    .create_context(None)
    .expect("a DDS participant");
    let participant = context.domain_participant();
    // The services' QoS, as every node of the graph uses it.
    let qos = QosPolicies::from(&qos::services());
    let rq = participant
        .create_topic(
            format!("rq/{service}Request"),
            format!("{type_prefix}_Request_"),
            &qos,
            TopicKind::NoKey,
        )
        .unwrap();
    let rr = participant
        .create_topic(
            format!("rr/{service}Reply"),
            format!("{type_prefix}_Response_"),
            &qos,
            TopicKind::NoKey,
        )
        .unwrap();
    let publisher = participant.create_publisher(&qos).unwrap();
    let subscriber = participant.create_subscriber(&qos).unwrap();
    let writer: DataWriter<Req> = publisher.create_datawriter_no_key_cdr(&rq, None).unwrap();
    // The participant numbers its entities in order: the reader made next gets this id
    // (the key after the writer's, the kind of a user-defined reader without a key).
    let mut id = writer.guid().to_bytes();
    let key = u32::from_be_bytes([0, id[12], id[13], id[14]]) + 1;
    id[12..15].copy_from_slice(&key.to_be_bytes()[1..]);
    id[15] = READER_NO_KEY;
    let reader_guid = GUID::from_bytes(id);

    let start = Instant::now();
    let matched = loop {
        if let Some(DataWriterStatus::PublicationMatched { .. }) = writer.try_recv_status() {
            break true;
        }
        if start.elapsed() > Duration::from_secs(20) {
            break false;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(
        matched,
        "the server's request reader never matched {service}'s request writer"
    );

    let options = WriteOptionsBuilder::new()
        .related_sample_identity(SampleIdentity {
            writer_guid: reader_guid,
            sequence_number: SequenceNumber::from(1),
        })
        .build();
    assert!(
        writer.write_with_options(request, options).is_ok(),
        "the request was not written"
    );
    // Acknowledged: the server has the request (its reader matched this writer, which
    // can take until this participant's next discovery announcement).
    let written = Instant::now();
    let acked = writer.wait_for_acknowledgments(Duration::from_secs(20));
    assert!(
        matches!(acked, Ok(true)),
        "the server did not acknowledge the request: {:?}",
        acked.map_err(|_| ())
    );
    if written.elapsed() > LATEST_ACK {
        return Err(written.elapsed());
    }
    std::thread::sleep(READER_DELAY);
    let reader_made = Timestamp::now();
    let mut reader: DataReader<Resp> = subscriber.create_datareader_no_key_cdr(&rr, None).unwrap();
    assert_eq!(
        reader.guid(),
        reader_guid,
        "the response reader got another id than the request named"
    );
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(5) {
        if let Ok(Some(sample)) = reader.take_next_sample() {
            let written = sample
                .sample_info()
                .source_timestamp()
                .expect("a server's response carries its source timestamp");
            assert!(
                written >= reader_made,
                "{service}'s response was written {:.3} s before the client's reader existed",
                reader_made.duration_since(written).to_nanoseconds() as f64 * 1e-9
            );
            return Ok(sample.into_value());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no response to {service} within 5 s");
}

#[test]
fn a_service_answers_a_client_whose_response_reader_it_matches_after_the_request() {
    let d = domain(125);
    let _planner = node("task_planner", d, &["-p", "planner:=offline"]);
    // task_planner's /stop: a Trigger served from its main loop (a blocking send).
    let response: TriggerResponse = call_with_a_late_reader(
        d,
        "stop",
        "std_srvs::srv::dds_::Trigger",
        TriggerRequest {
            structure_needs_at_least_one_member: 0,
        },
    );
    assert!(
        response.success && !response.message.is_empty(),
        "/stop refused: {response:?}"
    );
}

#[test]
fn a_parameter_service_answers_a_client_whose_response_reader_it_matches_after_the_request() {
    let d = domain(126);
    let _planner = node("task_planner", d, &["-p", "planner:=offline"]);
    // The parameter services run on the executor that also runs the spinner.
    let response: ListParametersResponse = call_with_a_late_reader(
        d,
        "task_planner/list_parameters",
        "rcl_interfaces::srv::dds_::ListParameters",
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    );
    assert!(
        response.names.iter().any(|n| n == "planner"),
        "task_planner's parameters, without `planner`: {response:?}"
    );
}

/// The bug: task_planner's main loop could answer `/stop` before smol first polled the
/// node's Spinner, which raised the "a Spinner keeps the match map" flag only then; the
/// server took that as "nothing is known", did not wait, and the response was lost (6 of
/// 15 runs of the test above with the machine loaded). The flag now stands from the
/// Spinner's creation until it is dropped; the matches that come before it first runs wait
/// in the participant's status queue.
#[test]
fn a_server_waits_for_its_requester_from_the_moment_its_spinner_exists() {
    use arm_planner_runtime::ros2_client::{
        rcl_interfaces::{ListParametersRequest as Request, ListParametersResponse as Response},
        request_id::RmwRequestId,
        Gid, Name, NodeName, NodeOptions, Server, ServiceMapping, ServiceTypeName,
    };
    let context = DiscoveryConfig {
        domain_id: domain(127),
        range: DiscoveryRange::Localhost,
    }
    .create_context(None)
    .expect("a DDS participant");
    let mut ros_node = context
        .new_node(
            NodeName::new("/", "late_spinner").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let server: Server<Request, Response> = ros_node
        .create_server(
            ServiceMapping::Enhanced,
            &Name::new("/", "probe").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
            qos::services(),
            qos::services(),
        )
        .unwrap();
    // A requester no one has matched: a reader of a participant that does not exist.
    let mut id = [0x5a; 16];
    id[15] = READER_NO_KEY;
    let request = RmwRequestId {
        writer_gid: Gid::from(id),
        sequence_number: 1,
    };
    assert!(
        server.is_requester_matched(&request),
        "with no Spinner nothing is known, and the server should not wait"
    );
    let spinner = ros_node.spinner().unwrap();
    assert!(
        !server.is_requester_matched(&request),
        "a Spinner exists but has not run: the server must wait for the requester's match"
    );
    drop(spinner);
    assert!(
        server.is_requester_matched(&request),
        "the Spinner is gone: nothing keeps the match map, and the server should not wait"
    );
}
