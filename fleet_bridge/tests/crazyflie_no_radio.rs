//! With no Crazyradio, the real backend returns errors instead of panicking, and the other
//! drones (and the bridge) keep going.
#![cfg(feature = "crazyflie")]

use crazyswarm2::DroneOp;
use fleet_bridge::backend::crazyflie::{radio_present, CrazyflieBackend, CrazyflieOptions};
use fleet_bridge::backend::BackendError;
use fleet_bridge::{DroneId, FleetBackend};
use node_kit::MonoTime as M;
use std::time::{Duration, Instant};

fn backend(rt: &tokio::runtime::Runtime, check_radio: bool) -> CrazyflieBackend {
    CrazyflieBackend::new(
        rt.handle().clone(),
        [
            (
                DroneId::from("cf1"),
                "radio://0/80/2M/E7E7E7E701".to_owned(),
            ),
            (
                DroneId::from("cf2"),
                "radio://0/80/2M/E7E7E7E702".to_owned(),
            ),
        ],
        CrazyflieOptions {
            check_radio,
            connect_timeout_s: 3.0,
            ..Default::default()
        },
    )
}

#[test]
fn connect_without_radio_returns_no_radio_error() {
    if radio_present() {
        eprintln!("a Crazyradio is plugged in; this test is about machines without one");
        return;
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    let mut b = backend(&rt, true);
    for id in ["cf1", "cf2"] {
        match b.connect(&DroneId::from(id), M(0.0)) {
            Err(BackendError::NoRadio { id: got, .. }) => assert_eq!(got.as_str(), id),
            other => panic!("{id}: expected NoRadio, got {other:?}"),
        }
    }
}

#[test]
fn panic_inside_crazyradio_is_contained_to_that_drone() {
    if radio_present() {
        return;
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    // Skip the sysfs check so the link task really hits crazyradio/libusb.
    let mut b = backend(&rt, false);
    let cf1 = DroneId::from("cf1");
    b.connect(&cf1, M(0.0))
        .expect("connect only spawns the link task");
    let deadline = Instant::now() + Duration::from_secs(8);
    let err = loop {
        match b.poll_telemetry(&cf1, M(0.0)) {
            Err(e) => break e,
            Ok(_) if Instant::now() > deadline => panic!("link never failed"),
            Ok(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    assert!(matches!(err, BackendError::TaskFailed { .. }), "{err:?}");
    // Calls on the failed drone return errors, not panics.
    let takeoff = DroneOp::Takeoff {
        height_m: 1.0,
        duration_s: 2.0,
    };
    assert!(b.send(&cf1, &takeoff, M(0.1)).is_err());
    // The other drone is untouched: not connected yet, but the backend still answers.
    assert!(b.poll_telemetry(&DroneId::from("cf2"), M(0.1)).is_ok());
}

#[test]
#[ignore = "needs a Crazyradio and a powered Crazyflie at radio://0/80/2M/E7E7E7E701"]
fn connects_to_a_real_crazyflie() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    let mut b = backend(&rt, true);
    let cf1 = DroneId::from("cf1");
    b.connect(&cf1, M(0.0)).expect("radio present");
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if b.poll_telemetry(&cf1, M(0.0)).is_ok_and(|t| t.link_ok()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("not connected");
}
