use super::*;
use bag::BagReader;
use msg::builtin_interfaces::msg::Time;

fn pose(x: f64, stamp_ns: i64) -> PoseStamped {
    let mut p = PoseStamped::default();
    p.header.stamp = Time::from_nanos(stamp_ns);
    p.header.frame_id = "world".into();
    p.pose.position.x = x;
    p.pose.orientation.w = 1.0;
    p
}

const T0: u64 = 1_700_000_000_000_000_000;

#[test]
fn messages_in_bag_out_read_back_with_times_and_values() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let ids = vec!["cf1".to_string(), "cf2".to_string()];
    let mut rec = Recorder::create(&dir, &ids, RecorderOptions::default()).unwrap();
    for k in 0..10u64 {
        let stamp = T0 + k * 10_000_000;
        rec.record(
            "/cf1/pose",
            &pose(k as f64, stamp as i64),
            stamp + 1_000,
            None,
        )
        .unwrap();
    }
    let mut tw = Twist::default();
    tw.linear.x = 0.7;
    tw.angular.z = -0.2;
    // Twist has no header: publish time = DDS source time.
    rec.record("/cf2/cmd_vel", &tw, T0 + 5_000, Some(T0 + 4_000))
        .unwrap();
    let st = ControllerStatus {
        agent_id: "cf2".into(),
        mode: ControllerStatus::MODE_RELAXED,
        v_cmd: 0.5,
        ..Default::default()
    };
    // Zero header stamp → publish time falls back to the receive time.
    rec.record("/cf2/controller_status", &st, T0 + 6_000, None)
        .unwrap();
    assert_eq!(rec.message_count(), 12);
    let summary = rec.finish().unwrap();
    assert_eq!(summary.metadata.message_count, 12);

    let bag = BagReader::open(&dir).unwrap();
    // Every suite topic of every drone is listed, even those never published.
    for id in &ids {
        for t in SuiteTopic::ALL {
            assert!(
                bag.topic_message_count(&t.topic(id)).is_some(),
                "{} missing",
                t.topic(id)
            );
        }
    }
    assert_eq!(bag.topic_message_count("/cf1/pose"), Some(10));
    assert_eq!(bag.topic_message_count("/cf1/wake"), Some(0));
    let msgs: Vec<_> = bag.messages().collect::<Result<_, _>>().unwrap();
    assert_eq!(msgs.len(), 12);
    let poses: Vec<_> = msgs.iter().filter(|m| &*m.topic == "/cf1/pose").collect();
    for (k, m) in poses.iter().enumerate() {
        let p: PoseStamped = msg::cdr::from_slice(&m.data).unwrap();
        assert_eq!(p.pose.position.x, k as f64);
        assert_eq!(m.publish_time_ns, T0 + k as u64 * 10_000_000);
        assert_eq!(m.log_time_ns, m.publish_time_ns + 1_000);
        assert_eq!(&*m.type_name, "geometry_msgs/msg/PoseStamped");
    }
    let c = msgs.iter().find(|m| &*m.topic == "/cf2/cmd_vel").unwrap();
    assert_eq!(c.publish_time_ns, T0 + 4_000);
    let t: Twist = msg::cdr::from_slice(&c.data).unwrap();
    assert_eq!((t.linear.x, t.angular.z), (0.7, -0.2));
    let s = msgs
        .iter()
        .find(|m| &*m.topic == "/cf2/controller_status")
        .unwrap();
    assert_eq!(s.publish_time_ns, T0 + 6_000);
    let st2: ControllerStatus = msg::cdr::from_slice(&s.data).unwrap();
    assert_eq!(st2.mode, ControllerStatus::MODE_RELAXED);
    assert_eq!(st2.agent_id, "cf2");
}

#[test]
fn unknown_drone_topic_is_added_on_first_message() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let mut rec = Recorder::create(&dir, &[], RecorderOptions::default()).unwrap();
    rec.record("/cf9/pose", &pose(1.0, T0 as i64), T0, None)
        .unwrap();
    rec.finish().unwrap();
    let bag = BagReader::open(&dir).unwrap();
    assert_eq!(bag.topic_message_count("/cf9/pose"), Some(1));
}

#[test]
fn tick_flushes_once_per_period() {
    let tmp = tempfile::tempdir().unwrap();
    let opts = RecorderOptions {
        flush_period_s: 0.5,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&tmp.path().join("b"), &[], opts).unwrap();
    let flushed: Vec<bool> = [0.0, 0.2, 0.49, 0.5, 0.7, 1.01]
        .iter()
        .map(|&t| rec.tick(MonoTime(t)).unwrap())
        .collect();
    assert_eq!(flushed, vec![false, false, false, true, false, true]);
    assert_eq!(rec.flushes(), 2);
}

#[test]
fn flushed_messages_survive_a_crash_without_finish() {
    // A killed recorder never runs finish(); what was flushed must still be in the MCAP.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    // Uncompressed chunks, so the bytes on disk can be searched.
    let opts = RecorderOptions {
        writer: WriterOptions {
            compression: bag::ChunkCompression::None,
            ..WriterOptions::default()
        },
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&dir, &["cf1".into()], opts).unwrap();
    rec.record("/cf1/pose", &pose(3.0, T0 as i64), T0, None)
        .unwrap();
    rec.tick(MonoTime(0.0)).unwrap();
    let before = std::fs::metadata(dir.join("bag_0.mcap")).unwrap().len();
    assert!(rec.tick(MonoTime(1.0)).unwrap());
    let mcap = std::fs::read(dir.join("bag_0.mcap")).unwrap();
    std::mem::forget(rec); // no Drop: as if SIGKILLed
                           // The schema name and the chunk were written to the file before the crash.
    let needle = b"geometry_msgs/msg/PoseStamped";
    assert!(mcap.windows(needle.len()).any(|w| w == needle));
    assert!(
        mcap.len() as u64 > before,
        "flush wrote nothing: {before} -> {} bytes",
        mcap.len()
    );
}
