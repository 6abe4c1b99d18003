//! The service style reaches ros2-client: a client and a server of one style complete a call
//! over real RustDDS, in each style; a Fast DDS client never gets an answer from a Cyclone
//! server (why a lab must set `fleet.service_mapping` to its RMW's).

use std::time::{Duration, Instant};

use msg::std_srvs::srv::{Empty, EmptyRequest, EmptyResponse};
use ros_io::{RosNode, ServiceStyle};

/// Own domains, apart from the other ros_io tests (build.rs 160..190, graph.rs 190..200,
/// waiter.rs 200..230, transport.rs 230..233).
fn domain(k: u16) -> u16 {
    20 + 3 * (std::process::id() % 20) as u16 + k
}

/// One call from a `client` style client to a `server` style server; true if answered
/// within `within`.
fn call(k: u16, client: ServiceStyle, server: ServiceStyle, within: Duration) -> bool {
    let mut a = RosNode::with_domain(domain(k), "/", "style_server").expect("server node");
    a.set_service_style(server);
    let srv = a.server::<Empty>("/style_probe").expect("server");
    let mut b = RosNode::with_domain(domain(k), "/", "style_client").expect("client node");
    b.set_service_style(client);
    assert_eq!(b.service_style(), client);
    let cli = b.client::<Empty>("/style_probe").expect("client");
    let t0 = Instant::now();
    let mut sent = None;
    while t0.elapsed() < within {
        if sent.is_none() && b.wait_for_service(&cli, Duration::from_millis(50)).is_ok() {
            sent = cli.send(EmptyRequest::default()).ok();
        }
        if let Ok(Some((rid, _))) = srv.try_request() {
            let _ = srv.respond(rid, EmptyResponse::default());
        }
        if let (Some(id), Ok(Some((rid, _)))) = (sent, cli.try_response()) {
            if rid == id {
                return true;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[test]
fn clients_and_servers_of_one_style_talk_in_every_style() {
    for (k, s) in [
        ServiceStyle::FastDds,
        ServiceStyle::Cyclone,
        ServiceStyle::Basic,
    ]
    .into_iter()
    .enumerate()
    {
        assert!(
            call(k as u16, s, s, Duration::from_secs(10)),
            "{s:?} ↔ {s:?} unanswered"
        );
    }
}

#[test]
fn a_fast_dds_client_gets_no_answer_from_a_cyclone_server() {
    assert!(!call(
        10,
        ServiceStyle::FastDds,
        ServiceStyle::Cyclone,
        Duration::from_secs(3)
    ));
}
