mod common;

use std::collections::HashMap;
use std::fs;

use bag::{
    decode, encode, BagError, BagReader, BagWriter, ChunkCompression, QosDuration, QosReliability,
    TopicQos, WriterOptions,
};
use common::*;

const T0: u64 = 1_700_000_000_000_000_000;

fn twist(i: u32) -> Twist {
    Twist {
        linear: Vector3 {
            x: f64::from(i),
            y: -0.5,
            z: 0.25,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: f64::from(i) * 0.01,
        },
    }
}

fn header(i: u32) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000 + i as i32,
            nanosec: i * 1000,
        },
        frame_id: format!("cf{i}"),
    }
}

fn write_sample(dir: &std::path::Path, compression: ChunkCompression) -> bag::BagSummary {
    let opts = WriterOptions {
        compression,
        // Small chunks so the test crosses several chunk boundaries.
        chunk_size_bytes: 4096,
        ..WriterOptions::default()
    };
    let mut bag = BagWriter::create(dir, opts).expect("create");
    let cmd = bag
        .add_topic(
            "/cf1/cmd_vel",
            "geometry_msgs/msg/Twist",
            &twist_definition(),
            TopicQos::default(),
        )
        .expect("add twist");
    let hdr = bag
        .add_topic(
            "/cf1/header",
            "std_msgs/msg/Header",
            &header_definition(),
            TopicQos::sensor_data(),
        )
        .expect("add header");
    let twist2 = bag
        .add_topic(
            "/cf2/cmd_vel",
            "geometry_msgs/msg/Twist",
            &twist_definition(),
            TopicQos::latched(),
        )
        .expect("add second twist topic");
    for i in 0..500u32 {
        let t = T0 + u64::from(i) * 1_000_000;
        bag.write(cmd, t, t - 10, &encode(&twist(i)).unwrap())
            .unwrap();
        if i % 2 == 0 {
            bag.write(hdr, t + 1, t, &encode(&header(i)).unwrap())
                .unwrap();
        }
        if i % 5 == 0 {
            bag.write(twist2, t + 2, t, &encode(&twist(i + 1000)).unwrap())
                .unwrap();
        }
    }
    bag.finish().expect("finish")
}

#[test]
fn round_trip_preserves_topics_types_times_and_payloads() {
    for compression in [
        ChunkCompression::Zstd,
        ChunkCompression::Lz4,
        ChunkCompression::None,
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("flight");
        let summary = write_sample(&dir, compression);
        assert_eq!(summary.metadata.message_count, 500 + 250 + 100);
        assert!(dir.join("flight_0.mcap").is_file());
        assert!(dir.join("metadata.yaml").is_file());

        let reader = BagReader::open(&dir).expect("open");
        assert_eq!(
            reader.metadata(),
            &summary.metadata,
            "metadata.yaml parses back to what was written"
        );
        let mut twists = Vec::new();
        let mut headers = Vec::new();
        let mut twist2 = Vec::new();
        for msg in reader.messages() {
            let msg = msg.expect("message");
            match (&*msg.topic, &*msg.type_name) {
                ("/cf1/cmd_vel", "geometry_msgs/msg/Twist") => {
                    assert_eq!(msg.publish_time_ns + 10, msg.log_time_ns);
                    twists.push((msg.log_time_ns, decode::<Twist>(&msg.data).unwrap()));
                }
                ("/cf1/header", "std_msgs/msg/Header") => {
                    headers.push(decode::<Header>(&msg.data).unwrap())
                }
                ("/cf2/cmd_vel", "geometry_msgs/msg/Twist") => {
                    twist2.push(decode::<Twist>(&msg.data).unwrap())
                }
                other => panic!("unexpected {other:?}"),
            }
        }
        assert_eq!(twists.len(), 500);
        for (i, (t, tw)) in twists.iter().enumerate() {
            assert_eq!(*t, T0 + i as u64 * 1_000_000);
            assert_eq!(*tw, twist(i as u32));
        }
        assert_eq!(headers, (0..500).step_by(2).map(header).collect::<Vec<_>>());
        assert_eq!(
            twist2,
            (0..500)
                .step_by(5)
                .map(|i| twist(i + 1000))
                .collect::<Vec<_>>()
        );
        assert_eq!(
            reader.definition("geometry_msgs/msg/Twist"),
            Some(twist_definition().as_str())
        );
    }
}

#[test]
fn metadata_counts_agree_with_mcap_statistics_and_iteration() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("counts");
    write_sample(&dir, ChunkCompression::Zstd);
    let reader = BagReader::open(&dir).unwrap();
    let md = reader.metadata();
    let stats = reader.mcap_stats().unwrap();
    assert_eq!(md.message_count, stats.message_count);
    assert_eq!(md.starting_time_ns, stats.message_start_time_ns);
    assert_eq!(
        md.starting_time_ns + md.duration_ns,
        stats.message_end_time_ns
    );
    assert_eq!(md.files.len(), 1);
    assert_eq!(md.files[0].message_count, md.message_count);
    let mut iterated: HashMap<String, u64> = HashMap::new();
    for m in reader.messages() {
        *iterated.entry(m.unwrap().topic.to_string()).or_default() += 1;
    }
    for t in reader.topics() {
        assert_eq!(
            Some(&t.message_count),
            stats.per_topic.get(&t.name),
            "{}",
            t.name
        );
        assert_eq!(Some(&t.message_count), iterated.get(&t.name), "{}", t.name);
    }
    assert_eq!(reader.topic_message_count("/cf1/header"), Some(250));
    assert_eq!(
        reader.topics().iter().map(|t| t.message_count).sum::<u64>(),
        md.message_count
    );
    let hdr = reader
        .topics()
        .iter()
        .find(|t| t.name == "/cf1/header")
        .unwrap();
    assert_eq!(hdr.offered_qos_profiles, vec![TopicQos::sensor_data()]);
    assert_eq!(
        hdr.offered_qos_profiles[0].reliability,
        QosReliability::BestEffort
    );
}

#[test]
fn metadata_yaml_has_the_jazzy_v9_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("golden");
    let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let t = bag
        .add_topic_with_hash(
            "/chatter",
            "geometry_msgs/msg/Twist",
            &twist_definition(),
            TopicQos::default(),
            "RIHS01_abc",
        )
        .unwrap();
    bag.write(t, 1000, 900, &encode(&twist(1)).unwrap())
        .unwrap();
    bag.write(t, 3500, 3400, &encode(&twist(2)).unwrap())
        .unwrap();
    bag.finish().unwrap();
    let text = fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let inf = "sec: 9223372036\n              nsec: 854775807";
    let expected = format!(
        "rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 2500
  starting_time:
    nanoseconds_since_epoch: 1000
  message_count: 2
  topics_with_message_count:
    - topic_metadata:
        name: /chatter
        type: geometry_msgs/msg/Twist
        serialization_format: cdr
        offered_qos_profiles:
          - history: keep_last
            depth: 10
            reliability: reliable
            durability: volatile
            deadline:
              {inf}
            lifespan:
              {inf}
            liveliness: automatic
            liveliness_lease_duration:
              {inf}
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_abc
      message_count: 2
  compression_format: \"\"
  compression_mode: \"\"
  relative_file_paths:
    - golden_0.mcap
  files:
    - path: golden_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1000
      duration:
        nanoseconds: 2500
      message_count: 2
  custom_data: ~
  ros_distro: jazzy
"
    );
    assert_eq!(text, expected);
}

#[test]
fn channel_metadata_carries_qos_string_like_rosbag2() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("chan");
    let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let qos = TopicQos {
        deadline: QosDuration {
            sec: 0,
            nsec: 50_000_000,
        },
        ..TopicQos::sensor_data()
    };
    bag.add_topic("/x", "geometry_msgs/msg/Twist", &twist_definition(), qos)
        .unwrap();
    bag.finish().unwrap();
    let bytes = fs::read(dir.join("chan_0.mcap")).unwrap();
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let ch = summary.channels.values().next().unwrap();
    assert_eq!(ch.message_encoding, "cdr");
    let schema = ch.schema.as_ref().unwrap();
    assert_eq!(
        (schema.name.as_str(), schema.encoding.as_str()),
        ("geometry_msgs/msg/Twist", "ros2msg")
    );
    let s = &ch.metadata["offered_qos_profiles"];
    assert!(
        s.starts_with("- history: keep_last\n  depth: 5\n  reliability: best_effort\n"),
        "{s}"
    );
    assert!(
        s.contains("  deadline:\n    sec: 0\n    nsec: 50000000\n"),
        "{s}"
    );
    assert!(s.ends_with("avoid_ros_namespace_conventions: false"), "{s}");
    assert_eq!(
        bag::parse_qos_profiles(&serde_yaml_ng::Value::String(s.clone())),
        vec![qos]
    );
    assert_eq!(ch.metadata["topic_type_hash"], "");
    // The rosbag2 metadata record holds the same metadata as metadata.yaml.
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "rosbag2")
        .unwrap();
    let rec = mcap::read::metadata(&bytes, idx).unwrap();
    let inner: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&rec.metadata["serialized_metadata"]).unwrap();
    assert_eq!(inner["version"].as_u64(), Some(9));
    assert_eq!(
        inner["relative_file_paths"][0].as_str(),
        Some("chan_0.mcap")
    );
}

#[test]
fn dropping_without_finish_still_leaves_a_readable_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("dropped");
    {
        let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
        let t = bag
            .add_topic(
                "/a",
                "geometry_msgs/msg/Twist",
                &twist_definition(),
                TopicQos::default(),
            )
            .unwrap();
        for i in 0..10 {
            bag.write(t, T0 + i, T0 + i, &encode(&twist(i as u32)).unwrap())
                .unwrap();
        }
    }
    let reader = BagReader::open(&dir).unwrap();
    assert_eq!(reader.metadata().message_count, 10);
    assert_eq!(reader.messages().filter(|m| m.is_ok()).count(), 10);
}

#[test]
fn empty_bag_is_valid() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("empty");
    let bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let s = bag.finish().unwrap();
    assert_eq!(s.metadata.message_count, 0);
    let reader = BagReader::open(&dir).unwrap();
    assert_eq!(reader.messages().count(), 0);
    assert_eq!(reader.mcap_stats().unwrap().message_count, 0);
}

#[test]
fn create_refuses_a_non_empty_folder_but_accepts_an_empty_one() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("occupied");
    fs::create_dir(&dir).unwrap();
    BagWriter::create(&dir, WriterOptions::default())
        .unwrap()
        .finish()
        .unwrap();
    assert!(matches!(
        BagWriter::create(&dir, WriterOptions::default()),
        Err(BagError::DirectoryNotEmpty(_))
    ));
}

#[test]
fn bad_inputs_to_the_writer_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = BagWriter::create(&tmp.path().join("a"), WriterOptions::default()).unwrap();
    let mut b = BagWriter::create(&tmp.path().join("b"), WriterOptions::default()).unwrap();
    let def = twist_definition();
    assert!(matches!(
        a.add_topic("/t", "Twist", &def, TopicQos::default()),
        Err(BagError::InvalidTypeName(_))
    ));
    assert!(matches!(
        a.add_topic("", "geometry_msgs/msg/Twist", &def, TopicQos::default()),
        Err(BagError::InvalidTopicName(_))
    ));
    let t = a
        .add_topic("/t", "geometry_msgs/msg/Twist", &def, TopicQos::default())
        .unwrap();
    assert_eq!(
        a.add_topic("/t", "geometry_msgs/msg/Twist", &def, TopicQos::default())
            .unwrap(),
        t
    );
    assert!(matches!(
        a.add_topic(
            "/t",
            "std_msgs/msg/Header",
            &header_definition(),
            TopicQos::default()
        ),
        Err(BagError::TopicTypeConflict { .. })
    ));
    // An id from another writer with fewer topics is rejected, not a panic.
    let other = b
        .add_topic("/u", "geometry_msgs/msg/Twist", &def, TopicQos::default())
        .unwrap();
    let _ = b
        .add_topic("/v", "geometry_msgs/msg/Twist", &def, TopicQos::default())
        .unwrap();
    let v = b
        .add_topic("/w", "geometry_msgs/msg/Twist", &def, TopicQos::default())
        .unwrap();
    assert!(matches!(
        a.write(v, 0, 0, &[]),
        Err(BagError::UnknownTopic(_))
    ));
    // Arbitrary bytes and extreme times are stored as given.
    a.write(t, u64::MAX, 0, &[0xff; 3]).unwrap();
    a.write(t, 0, u64::MAX, &[]).unwrap();
    let _ = other;
    let s = a.finish().unwrap();
    assert_eq!(s.metadata.duration_ns, u64::MAX);
    b.finish().unwrap();
}

#[test]
fn corrupt_or_missing_files_give_errors_not_panics() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("corrupt");
    write_sample(&dir, ChunkCompression::Zstd);
    let mcap_path = dir.join("corrupt_0.mcap");
    let good = fs::read(&mcap_path).unwrap();

    // Truncated at many points, and with flipped bytes: open() or iteration must error.
    let cut_points = [
        0,
        7,
        8,
        100,
        good.len() / 3,
        good.len() / 2,
        good.len() - 30,
        good.len() - 1,
    ];
    for cut in cut_points {
        fs::write(&mcap_path, &good[..cut]).unwrap();
        match BagReader::open(&dir) {
            Err(_) => {}
            Ok(r) => assert!(
                r.messages().any(|m| m.is_err()),
                "cut at {cut} went unnoticed"
            ),
        }
    }
    // Every 37th byte keeps this at seconds in debug builds; a full every-byte sweep
    // (40 k flips) was run once by hand and passed.
    for pos in (0..good.len()).step_by(37) {
        let mut bad = good.clone();
        bad[pos] ^= 0xA5;
        fs::write(&mcap_path, &bad).unwrap();
        if let Ok(r) = BagReader::open(&dir) {
            for m in r.messages().flatten() {
                let _ = decode::<Twist>(&m.data);
            }
            let _ = r.mcap_stats();
        }
    }
    fs::write(&mcap_path, b"definitely not an mcap file").unwrap();
    assert!(BagReader::open(&dir).is_err());
    fs::write(&mcap_path, &good).unwrap();
    assert!(BagReader::open(&dir).is_ok());

    let meta = dir.join("metadata.yaml");
    let good_meta = fs::read_to_string(&meta).unwrap();
    fs::write(&meta, "rosbag2_bagfile_information: [unclosed").unwrap();
    assert!(matches!(
        BagReader::open(&dir),
        Err(BagError::MetadataYaml(_))
    ));
    fs::write(&meta, good_meta.replace("version: 9", "version: 99")).unwrap();
    assert!(matches!(
        BagReader::open(&dir),
        Err(BagError::UnsupportedVersion(99))
    ));
    fs::write(
        &meta,
        good_meta.replace("storage_identifier: mcap", "storage_identifier: sqlite3"),
    )
    .unwrap();
    assert!(matches!(
        BagReader::open(&dir),
        Err(BagError::UnsupportedStorage(_))
    ));
    fs::write(&meta, &good_meta).unwrap();
    fs::remove_file(&mcap_path).unwrap();
    assert!(matches!(BagReader::open(&dir), Err(BagError::Io { .. })));
    assert!(matches!(
        BagReader::open(&tmp.path().join("nope")),
        Err(BagError::Io { .. })
    ));
}

#[test]
fn cdr_helpers_match_ros_wire_format_and_reject_garbage() {
    // geometry_msgs/Vector3{1,2,3}: header 00 01 00 00 then three LE f64.
    let bytes = encode(&Vector3 {
        x: 1.0,
        y: 2.0,
        z: 3.0,
    })
    .unwrap();
    assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
    assert_eq!(bytes.len(), 4 + 24);
    assert_eq!(&bytes[4..12], &1.0f64.to_le_bytes());
    // Header: int32 sec, uint32 nanosec, string (u32 len incl. NUL, bytes, NUL).
    let h = Header {
        stamp: Time { sec: 1, nanosec: 2 },
        frame_id: "map".into(),
    };
    let hb = encode(&h).unwrap();
    assert_eq!(
        &hb[4..],
        &[1, 0, 0, 0, 2, 0, 0, 0, 4, 0, 0, 0, b'm', b'a', b'p', 0]
    );
    assert_eq!(decode::<Header>(&hb).unwrap(), h);
    // Big-endian payloads decode too.
    let mut be = vec![0, 0, 0, 0];
    be.extend_from_slice(&7i32.to_be_bytes());
    be.extend_from_slice(&9u32.to_be_bytes());
    assert_eq!(decode::<Time>(&be).unwrap(), Time { sec: 7, nanosec: 9 });

    assert!(decode::<Twist>(&[]).is_err());
    assert!(decode::<Twist>(&[0, 1, 0]).is_err());
    assert!(decode::<Twist>(&[0, 1, 0, 0, 1, 2, 3]).is_err());
    assert!(decode::<Twist>(&[0, 7, 0, 0]).is_err());
    // A string length far past the end is an error, not an allocation or panic.
    assert!(
        decode::<Header>(&[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0xff]).is_err()
    );
    assert!(decode::<Vec<u8>>(&[0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f]).is_err());
}
