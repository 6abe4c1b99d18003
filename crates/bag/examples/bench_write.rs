//! Measures per-message write cost: `cargo run --release -p bag --example bench_write`.

use std::time::Instant;

use bag::{BagWriter, ChunkCompression, TopicQos, WriterOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u64 = 1_000_000;
    // A geometry_msgs/Twist payload (4 + 48 bytes) with varying content.
    let mut payload = vec![0u8, 1, 0, 0];
    payload.extend_from_slice(&[0u8; 48]);
    for compression in [
        ChunkCompression::Zstd,
        ChunkCompression::Lz4,
        ChunkCompression::None,
    ] {
        let tmp = std::env::temp_dir().join(format!(
            "anseroids_bag_bench_{compression:?}_{}",
            std::process::id()
        ));
        let opts = WriterOptions {
            compression,
            sync_on_finish: false,
            ..WriterOptions::default()
        };
        let mut bag = BagWriter::create(&tmp, opts)?;
        let topics: Vec<_> = (0..8)
            .map(|i| {
                bag.add_topic(
                    &format!("/cf{i}/cmd_vel"),
                    "geometry_msgs/msg/Twist",
                    "",
                    TopicQos::default(),
                )
            })
            .collect::<Result<_, _>>()?;
        let start = Instant::now();
        for i in 0..n {
            payload[4..12].copy_from_slice(&(i as f64).to_le_bytes());
            let t = 1_700_000_000_000_000_000 + i * 1_000_000;
            bag.write(topics[(i % 8) as usize], t, t, &payload)?;
        }
        let summary = bag.finish()?;
        let el = start.elapsed();
        let size = std::fs::metadata(&summary.mcap_path)?.len();
        println!(
            "{compression:?}: {n} msgs in {:.3} s = {:.0} ns/msg, file {:.1} MB",
            el.as_secs_f64(),
            el.as_nanos() as f64 / n as f64,
            size as f64 / 1e6
        );
        std::fs::remove_dir_all(&tmp)?;
    }
    Ok(())
}
